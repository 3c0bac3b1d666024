"""Service settings: one pydantic-settings class, read from `UAV_ROUTE_*` environment variables."""

from __future__ import annotations

import os
from pathlib import Path

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_MODEL_DIR = Path(__file__).resolve().parents[2] / "checkpoints"


class Settings(BaseSettings):
    """Everything the server reads from its environment; tests build their own instance."""

    model_config = SettingsConfigDict(env_prefix="UAV_ROUTE_", extra="forbid", frozen=True)

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    workers: int = Field(default=1, ge=1, le=64, description="uvicorn worker processes; one per container")
    model_dir: Path = Field(default=DEFAULT_MODEL_DIR, description="directory with the exported model")
    threads: int = Field(default=1, ge=1, le=256, description="inference intra-op threads per worker")
    max_concurrency: int | None = Field(
        default=None, ge=1, le=1024, description="requests planned at once; default cores // threads"
    )
    default_budget_ms: float = Field(default=200.0, gt=0, le=60000)
    max_budget_ms: float = Field(
        default=10000.0, gt=0, le=60000, description="larger latency_budget_ms requests are refused (422)"
    )
    max_points: int = Field(default=1000, ge=1, le=100_000)
    max_body_bytes: int = Field(default=1_048_576, ge=1024)
    body_timeout_s: float = Field(default=10.0, gt=0, le=600, description="408 when the body takes longer")
    shutdown_timeout_s: float = Field(
        default=25.0, gt=0, le=3600, description="on SIGTERM, how long in-flight requests may take to finish"
    )
    api_key: SecretStr | None = None
    api_key_file: Path | None = None
    degraded_ok: bool = Field(
        default=False, description="start with the classical fallback when the model cannot be loaded"
    )
    log_level: str = "info"

    @model_validator(mode="after")
    def _check_consistency(self) -> Settings:
        if self.default_budget_ms > self.max_budget_ms:
            raise ValueError(
                f"UAV_ROUTE_DEFAULT_BUDGET_MS ({self.default_budget_ms:g}) is above "
                f"UAV_ROUTE_MAX_BUDGET_MS ({self.max_budget_ms:g})"
            )
        if self.api_key is not None and self.api_key_file is not None:
            raise ValueError("set UAV_ROUTE_API_KEY or UAV_ROUTE_API_KEY_FILE, not both")
        if self.api_key is not None and not self.api_key.get_secret_value().strip():
            raise ValueError("UAV_ROUTE_API_KEY is empty")
        if self.api_key_file is not None:
            self.read_api_key()
        return self

    def read_api_key(self) -> bytes | None:
        """The configured key as bytes (None: no authentication); the file is read once at start-up."""
        if self.api_key is not None:
            return self.api_key.get_secret_value().strip().encode("utf-8")
        if self.api_key_file is None:
            return None
        try:
            key = self.api_key_file.read_text(encoding="utf-8").strip()
        except OSError as err:
            raise ValueError(
                f"cannot read UAV_ROUTE_API_KEY_FILE {self.api_key_file}: {err.strerror}"
            ) from None
        if not key:
            raise ValueError(f"UAV_ROUTE_API_KEY_FILE {self.api_key_file} is empty")
        return key.encode("utf-8")

    @property
    def planning_concurrency(self) -> int:
        if self.max_concurrency is not None:
            return self.max_concurrency
        return max(1, (os.cpu_count() or 1) // self.threads)
