"""uav-route: online routing of battery-powered UAVs with wireless recharging."""

__version__ = "0.1.0"
