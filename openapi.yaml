openapi: 3.1.0
info:
  title: uav-route
  description: |
    Online routing for battery-powered rotary-wing UAVs that recharge wirelessly at their base.
    POST a base, task points, UAV and charger to `/route`; get a feasible route with per-leg
    state of charge and hover-charging times (docs/API.md, docs/PROBLEM.md).
    Index convention: 0 is the base station, i is `points[i-1]`.
    Every refusal is a JSON `ErrorBody` naming the field and the point indices.
  version: 0.1.0
paths:
  /route:
    post:
      summary: Plan a feasible route for one UAV
      operationId: post_route_route_post
      security:
      - {}
      - HTTPBearer: []
      parameters:
      - name: format
        in: query
        required: false
        schema:
          enum:
          - json
          - geojson
          - plan
          - wpl
          type: string
          description: json (default), geojson, plan (QGroundControl) or wpl (QGC waypoint list)
          default: json
          title: Format
        description: json (default), geojson, plan (QGroundControl) or wpl (QGC waypoint list)
      - name: uav_id
        in: query
        required: false
        schema:
          anyOf:
          - type: string
          - type: 'null'
          description: 'a fleet request''s plan or wpl export: the id of the UAV whose mission it is (needed
            with more than one UAV)'
          title: Uav Id
        description: 'a fleet request''s plan or wpl export: the id of the UAV whose mission it is (needed
          with more than one UAV)'
      responses:
        '200':
          description: A feasible route; `format` picks the representation
          content:
            application/json:
              schema:
                oneOf:
                - $ref: '#/components/schemas/RouteResponse'
                - $ref: '#/components/schemas/QgcPlan'
                - $ref: '#/components/schemas/FleetResponse'
            application/geo+json:
              schema:
                type: object
            text/plain:
              schema:
                type: string
        '400':
          description: Malformed JSON, or an output format this build cannot render
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '401':
          description: API key missing or wrong (only when the server has one configured)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '408':
          description: The request body did not arrive in time
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '413':
          description: Request body larger than the configured limit
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '415':
          description: Content-Type is not JSON
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '422':
          description: 'The request is invalid or cannot be routed; `field` and `point_indices` say where.
            Besides the schema, one cross-field rule: a geographic export (`format` geojson, plan or wpl,
            or `include_geojson`) of an x/y request needs `origin` (422 naming `origin`)'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
        '503':
          description: The service has not finished starting
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErrorBody'
      requestBody:
        required: true
        description: 'One routing request (docs/API.md). Strict: no string/boolean coercion, no NaN/Infinity.'
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/RouteRequest'
  /healthz:
    get:
      summary: 'Liveness: the process answers'
      operationId: healthz_healthz_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                additionalProperties:
                  type: string
                type: object
                title: Response Healthz Healthz Get
  /readyz:
    get:
      summary: 'Readiness: the learned model is loaded and warmed up'
      operationId: readyz_readyz_get
      responses:
        '200':
          description: Successful Response
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
        '503':
          description: 'Not ready: starting, or serving the classical fallback only'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
  /metrics:
    get:
      summary: Prometheus metrics (text exposition format)
      operationId: metrics_metrics_get
      responses:
        '200':
          description: Successful Response
          content:
            text/plain:
              schema:
                type: string
components:
  schemas:
    ChargerSpec:
      additionalProperties: false
      description: Wireless charger at the base; defaults as PROBLEM.md section 3 fixes them.
      properties:
        tx_power_dbw:
          default: 58.0
          title: Tx Power Dbw
          type: number
        tx_gain_dbi:
          default: 58.0
          title: Tx Gain Dbi
          type: number
        rx_gain_dbi:
          default: 0.0
          title: Rx Gain Dbi
          type: number
        frequency_hz:
          default: 915000000.0
          title: Frequency Hz
          type: number
        rf_dc_efficiency:
          default: 0.6
          title: Rf Dc Efficiency
          type: number
        activation_power_dbw:
          default: 17.0
          title: Activation Power Dbw
          type: number
        hover_height_m:
          default: 10.0
          title: Hover Height M
          type: number
        max_charge_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Max Charge Power W
      title: ChargerSpec
      type: object
    DecodingOut:
      properties:
        strategy:
          title: Strategy
          type: string
        width:
          anyOf:
          - type: integer
          - type: 'null'
          default: null
          title: Width
        compute_ms:
          description: 'the planner''s time: decoding and refinement, milliseconds'
          title: Compute Ms
          type: number
        wall_ms:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          description: the server's time from the request's arrival to this body being ready (reading
            and parsing the body, checking, planning, re-checking, serialising), milliseconds; the latency
            budget is counted on it
          title: Wall Ms
        budget_ms:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Budget Ms
        refined:
          default: false
          title: Refined
          type: boolean
        fallback:
          default: false
          title: Fallback
          type: boolean
        fallback_reason:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          title: Fallback Reason
      required:
      - strategy
      - compute_ms
      title: DecodingOut
      type: object
    ErrorBody:
      properties:
        error:
          type: string
          title: Error
        field:
          anyOf:
          - type: string
          - type: 'null'
          title: Field
        point_indices:
          items:
            type: integer
          type: array
          title: Point Indices
        details:
          anyOf:
          - items:
              additionalProperties: true
              type: object
            type: array
          - type: 'null'
          title: Details
      type: object
      required:
      - error
      title: ErrorBody
    FleetDecodingOut:
      properties:
        strategy:
          title: Strategy
          type: string
        compute_ms:
          title: Compute Ms
          type: number
        wall_ms:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Wall Ms
        budget_ms:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Budget Ms
        stages:
          items:
            additionalProperties: true
            type: object
          title: Stages
          type: array
        fallback:
          default: false
          title: Fallback
          type: boolean
        fallback_reason:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          title: Fallback Reason
      required:
      - strategy
      - compute_ms
      title: FleetDecodingOut
      type: object
    FleetResponse:
      description: The 200 body for a request with `uavs`.
      properties:
        objective:
          enum:
          - makespan
          - total_time
          title: Objective
          type: string
        makespan_s:
          title: Makespan S
          type: number
        total_time_s:
          description: the sum of every UAV's finish_s
          title: Total Time S
          type: number
        flight_time_s:
          description: the sum of every UAV's flight time
          title: Flight Time S
          type: number
        pads:
          title: Pads
          type: integer
        fleet:
          items:
            $ref: '#/components/schemas/FleetUavOut'
          title: Fleet
          type: array
        timeline:
          items:
            $ref: '#/components/schemas/TimelineOut'
          title: Timeline
          type: array
        decoding:
          $ref: '#/components/schemas/FleetDecodingOut'
        model:
          anyOf:
          - $ref: '#/components/schemas/ModelOut'
          - type: 'null'
          default: null
        point_ids:
          anyOf:
          - items:
              anyOf:
              - type: string
              - type: 'null'
            type: array
          - type: 'null'
          default: null
          title: Point Ids
        coordinates:
          anyOf:
          - items:
              additionalProperties:
                type: number
              type: object
            type: array
          - type: 'null'
          default: null
          title: Coordinates
        sites:
          anyOf:
          - items:
              $ref: '#/components/schemas/SiteOut'
            type: array
          - type: 'null'
          default: null
          description: 'with `chargers`: every charging site, the base first (PROBLEM.md section 8)'
          title: Sites
        geojson:
          anyOf:
          - additionalProperties: true
            type: object
          - type: 'null'
          default: null
          description: 'with `include_geojson`: the fleet as a GeoJSON FeatureCollection'
          title: Geojson
      required:
      - objective
      - makespan_s
      - total_time_s
      - flight_time_s
      - pads
      - fleet
      - timeline
      - decoding
      title: FleetResponse
      type: object
    FleetTripOut:
      properties:
        points:
          items:
            type: integer
          title: Points
          type: array
        distance_m:
          title: Distance M
          type: number
        flight_s:
          title: Flight S
          type: number
        soc_at_return:
          title: Soc At Return
          type: number
        hover_charge_s:
          title: Hover Charge S
          type: number
        wait_s:
          description: time landed at the base after this trip, waiting for a free pad
          title: Wait S
          type: number
        charge_start_s:
          anyOf:
          - type: number
          - type: 'null'
          description: 'when its recharge starts on a pad (null: no recharge needed or counted)'
          title: Charge Start S
        from_site:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: 'with `chargers`: the id of the site the trip departs from (null: the UAV''s start)'
          title: From Site
        to_site:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: 'with `chargers`: the id of the site it lands at'
          title: To Site
      required:
      - points
      - distance_m
      - flight_s
      - soc_at_return
      - hover_charge_s
      - wait_s
      - charge_start_s
      title: FleetTripOut
      type: object
    FleetUavOut:
      properties:
        uav:
          description: the UAV's id
          title: Uav
          type: string
        route:
          items:
            type: integer
          title: Route
          type: array
        trips:
          items:
            $ref: '#/components/schemas/FleetTripOut'
          title: Trips
          type: array
        legs:
          items:
            $ref: '#/components/schemas/LegOut'
          title: Legs
          type: array
        mission_time_s:
          description: flight + task hovers + counted recharges (no waits)
          title: Mission Time S
          type: number
        wait_s:
          description: total time waiting for a pad
          title: Wait S
          type: number
        finish_s:
          description: 'mission_time_s + wait_s: when it lands after its last trip'
          title: Finish S
          type: number
        flight_time_s:
          title: Flight Time S
          type: number
        hover_charge_time_s:
          title: Hover Charge Time S
          type: number
        final_recharge_s:
          title: Final Recharge S
          type: number
        task_hover_time_s:
          title: Task Hover Time S
          type: number
        distance_m:
          title: Distance M
          type: number
        max_trip_distance_m:
          title: Max Trip Distance M
          type: number
      required:
      - uav
      - route
      - trips
      - legs
      - mission_time_s
      - wait_s
      - finish_s
      - flight_time_s
      - hover_charge_time_s
      - final_recharge_s
      - task_hover_time_s
      - distance_m
      - max_trip_distance_m
      title: FleetUavOut
      type: object
    FleetUavSpec:
      additionalProperties: false
      description: 'One UAV of a fleet (PROBLEM.md section 7): a unique id, the `uav` fields, an optional
        start.'
      properties:
        speed_mps:
          default: 10.0
          title: Speed Mps
          type: number
        battery_wh:
          default: 43.8
          title: Battery Wh
          type: number
        soc_min:
          default: 0.2
          title: Soc Min
          type: number
        mass_kg:
          default: 1.0
          title: Mass Kg
          type: number
        air_density:
          default: 1.225
          title: Air Density
          type: number
        rotor_radius_m:
          default: 0.25
          title: Rotor Radius M
          type: number
        rotor_solidity:
          default: 0.0998
          title: Rotor Solidity
          type: number
        profile_drag_coef:
          default: 0.012
          title: Profile Drag Coef
          type: number
        blade_angular_velocity:
          default: 400.0
          title: Blade Angular Velocity
          type: number
        induced_power_factor:
          default: 0.05
          title: Induced Power Factor
          type: number
        fuselage_flat_plate_m2:
          default: 0.0079
          title: Fuselage Flat Plate M2
          type: number
        flight_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Flight Power W
        hover_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Hover Power W
        id:
          maxLength: 200
          minLength: 1
          title: Id
          type: string
        start:
          anyOf:
          - $ref: '#/components/schemas/XYStart'
          - $ref: '#/components/schemas/LatLonStart'
          - type: 'null'
          default: null
          description: this UAV's position now (the request's coordinate kind) and soc in (0, 1]; its
            route then begins at index -1. Without it the UAV is at the base, full
          title: Start
        committed:
          anyOf:
          - items:
              minimum: 1
              type: integer
            maxItems: 10000
            type: array
          - type: 'null'
          default: null
          description: 'with `start`: 1-based point indices this UAV flies next, in this order (PROBLEM.md
            section 6); a point is committed by one UAV at most'
          title: Committed
      required:
      - id
      title: FleetUavSpec
      type: object
    LatLonChargingSite:
      additionalProperties: false
      description: A charging site in WGS84 degrees.
      properties:
        id:
          description: unique among the sites; not `base`
          maxLength: 200
          minLength: 1
          title: Id
          type: string
        pads:
          default: 1
          description: UAVs charged at once at this site
          maximum: 1000
          minimum: 1
          title: Pads
          type: integer
        tx_power_dbw:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Tx Power Dbw
        tx_gain_dbi:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Tx Gain Dbi
        rx_gain_dbi:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Rx Gain Dbi
        frequency_hz:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Frequency Hz
        rf_dc_efficiency:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Rf Dc Efficiency
        activation_power_dbw:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Activation Power Dbw
        hover_height_m:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Hover Height M
        max_charge_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Max Charge Power W
        lat:
          maximum: 90.0
          minimum: -90.0
          title: Lat
          type: number
        lon:
          maximum: 180.0
          minimum: -180.0
          title: Lon
          type: number
      required:
      - id
      - lat
      - lon
      title: LatLonChargingSite
      type: object
    LatLonPoint:
      additionalProperties: false
      description: A WGS84 point in degrees.
      properties:
        lat:
          maximum: 90.0
          minimum: -90.0
          title: Lat
          type: number
        lon:
          maximum: 180.0
          minimum: -180.0
          title: Lon
          type: number
        id:
          anyOf:
          - maxLength: 200
            type: string
          - type: 'null'
          default: null
          title: Id
        hover_s:
          default: 0.0
          description: task hover time at this point, seconds at hover power P(0) (PROBLEM.md section
            6)
          maximum: 86400.0
          minimum: 0.0
          title: Hover S
          type: number
      required:
      - lat
      - lon
      title: LatLonPoint
      type: object
    LatLonStart:
      additionalProperties: false
      description: Where the UAV is now in WGS84 degrees, and its state of charge in (0, 1].
      properties:
        lat:
          maximum: 90.0
          minimum: -90.0
          title: Lat
          type: number
        lon:
          maximum: 180.0
          minimum: -180.0
          title: Lon
          type: number
        soc:
          exclusiveMinimum: 0.0
          maximum: 1.0
          title: Soc
          type: number
      required:
      - lat
      - lon
      - soc
      title: LatLonStart
      type: object
    LegOut:
      properties:
        from:
          title: From
          type: integer
        to:
          title: To
          type: integer
        distance_m:
          title: Distance M
          type: number
        flight_s:
          title: Flight S
          type: number
        soc_depart:
          title: Soc Depart
          type: number
        soc_arrive:
          title: Soc Arrive
          type: number
        harvested_j:
          title: Harvested J
          type: number
      required:
      - from
      - to
      - distance_m
      - flight_s
      - soc_depart
      - soc_arrive
      - harvested_j
      title: LegOut
      type: object
    ModelOut:
      properties:
        name:
          title: Name
          type: string
        version:
          title: Version
          type: string
        sha256:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          title: Sha256
      required:
      - name
      - version
      title: ModelOut
      type: object
    Origin:
      additionalProperties: false
      description: WGS84 position of the base station of an x/y request (geographic exports only).
      properties:
        lat:
          maximum: 90.0
          minimum: -90.0
          title: Lat
          type: number
        lon:
          maximum: 180.0
          minimum: -180.0
          title: Lon
          type: number
      required:
      - lat
      - lon
      title: Origin
      type: object
    QgcPlan:
      additionalProperties: true
      description: 'A QGroundControl `.plan` file: the 200 body of `POST /route?format=plan`.'
      properties:
        fileType:
          const: Plan
          title: Filetype
          type: string
        version:
          title: Version
          type: integer
        groundStation:
          title: Groundstation
          type: string
        mission:
          additionalProperties: true
          title: Mission
          type: object
        geoFence:
          additionalProperties: true
          title: Geofence
          type: object
        rallyPoints:
          additionalProperties: true
          title: Rallypoints
          type: object
      required:
      - fileType
      - version
      - groundStation
      - mission
      - geoFence
      - rallyPoints
      title: QgcPlan
      type: object
    Readiness:
      properties:
        status:
          type: string
          enum:
          - ready
          - not_ready
          - starting
          title: Status
        planner:
          anyOf:
          - type: string
            enum:
            - learned
            - classical
          - type: 'null'
          title: Planner
        model:
          anyOf:
          - additionalProperties: true
            type: object
          - type: 'null'
          title: Model
        reason:
          anyOf:
          - type: string
          - type: 'null'
          title: Reason
      type: object
      required:
      - status
      - planner
      - model
      - reason
      title: Readiness
      description: 'GET /readyz: 200 with the learned model loaded and warmed up, else 503 and the reason.'
    RouteRequest:
      additionalProperties: false
      properties:
        base:
          anyOf:
          - $ref: '#/components/schemas/XYPoint'
          - $ref: '#/components/schemas/LatLonPoint'
          title: Base
        points:
          items:
            anyOf:
            - $ref: '#/components/schemas/XYPoint'
            - $ref: '#/components/schemas/LatLonPoint'
          minItems: 1
          title: Points
          type: array
        uav:
          $ref: '#/components/schemas/UavSpec'
        charger:
          $ref: '#/components/schemas/ChargerSpec'
        latency_budget_ms:
          anyOf:
          - exclusiveMinimum: 0
            maximum: 60000
            type: number
          - type: 'null'
          default: null
          title: Latency Budget Ms
        decoding:
          default: auto
          enum:
          - auto
          - greedy
          - sample
          - beam
          - multistart
          title: Decoding
          type: string
        samples:
          anyOf:
          - maximum: 10000
            minimum: 1
            type: integer
          - type: 'null'
          default: null
          title: Samples
        beam_width:
          anyOf:
          - maximum: 5000
            minimum: 1
            type: integer
          - type: 'null'
          default: null
          title: Beam Width
        augment:
          default: true
          title: Augment
          type: boolean
        refine:
          anyOf:
          - type: boolean
          - type: 'null'
          default: null
          title: Refine
        recharge_after_last_trip:
          default: false
          title: Recharge After Last Trip
          type: boolean
        seed:
          anyOf:
          - maximum: 4294967295
            minimum: 0
            type: integer
          - type: 'null'
          default: null
          title: Seed
        include_geojson:
          default: false
          title: Include Geojson
          type: boolean
        origin:
          anyOf:
          - $ref: '#/components/schemas/Origin'
          - type: 'null'
          default: null
          description: 'x/y requests only: the base station''s WGS84 {lat, lon}, needed for the geojson,
            plan and wpl exports (x east, y north around it); routing ignores it'
        altitude_m:
          default: 30.0
          description: flight altitude of the exported missions, metres above the base
          exclusiveMinimum: 0
          maximum: 10000
          title: Altitude M
          type: number
        start:
          anyOf:
          - $ref: '#/components/schemas/XYStart'
          - $ref: '#/components/schemas/LatLonStart'
          - type: 'null'
          default: null
          description: the UAV's position now (the request's coordinate kind) and soc in (0, 1]; routes
            then begin at index -1 (PROBLEM.md section 6). Without it the UAV waits at the base, full
          title: Start
        incumbent:
          anyOf:
          - items:
              minimum: -1
              type: integer
            maxItems: 20001
            type: array
          - type: 'null'
          default: null
          description: 're-planning: the route the UAV flies now over this request''s indices (from -1
            with a `start`); points it misses are inserted, and the answer is never longer than it'
          title: Incumbent
        committed:
          anyOf:
          - items:
              minimum: 1
              type: integer
            maxItems: 10000
            type: array
          - type: 'null'
          default: null
          description: 'with `start`: 1-based point indices the UAV flies next, in this order'
          title: Committed
        uavs:
          anyOf:
          - items:
              $ref: '#/components/schemas/FleetUavSpec'
            maxItems: 100
            minItems: 1
            type: array
          - type: 'null'
          default: null
          description: 'a fleet (PROBLEM.md section 7) in place of `uav`: the response then has `fleet`,
            `makespan_s` and `timeline` (docs/API.md); not with `uav`, `start` or `committed`'
          title: Uavs
        pads:
          default: 1
          description: 'charging pads at the base: UAVs charged at once (fleets)'
          maximum: 1000
          minimum: 1
          title: Pads
          type: integer
        chargers:
          anyOf:
          - items:
              anyOf:
              - $ref: '#/components/schemas/XYChargingSite'
              - $ref: '#/components/schemas/LatLonChargingSite'
            maxItems: 50
            minItems: 1
            type: array
          - type: 'null'
          default: null
          description: 'fleets: charging sites beyond the base (PROBLEM.md section 8), each with a unique
            id, a position (the request''s coordinate kind), pads and charger fields; site k (1-based)
            is route index -(k+1)'
          title: Chargers
        objective:
          default: makespan
          description: 'fleets: minimise the last UAV''s finish (ties: total flight time), or the sum
            of every UAV''s finish time'
          enum:
          - makespan
          - total_time
          title: Objective
          type: string
      required:
      - base
      - points
      title: RouteRequest
      type: object
    RouteResponse:
      properties:
        route:
          items:
            type: integer
          title: Route
          type: array
        trips:
          items:
            $ref: '#/components/schemas/TripOut'
          title: Trips
          type: array
        legs:
          items:
            $ref: '#/components/schemas/LegOut'
          title: Legs
          type: array
        mission_time_s:
          title: Mission Time S
          type: number
        flight_time_s:
          title: Flight Time S
          type: number
        hover_charge_time_s:
          title: Hover Charge Time S
          type: number
        final_recharge_s:
          title: Final Recharge S
          type: number
        task_hover_time_s:
          default: 0.0
          title: Task Hover Time S
          type: number
        distance_m:
          title: Distance M
          type: number
        max_trip_distance_m:
          title: Max Trip Distance M
          type: number
        decoding:
          $ref: '#/components/schemas/DecodingOut'
        model:
          $ref: '#/components/schemas/ModelOut'
        point_ids:
          anyOf:
          - items:
              anyOf:
              - type: string
              - type: 'null'
            type: array
          - type: 'null'
          default: null
          title: Point Ids
        coordinates:
          anyOf:
          - items:
              additionalProperties:
                type: number
              type: object
            type: array
          - type: 'null'
          default: null
          title: Coordinates
        geojson:
          anyOf:
          - additionalProperties: true
            type: object
          - type: 'null'
          default: null
          title: Geojson
      required:
      - route
      - trips
      - legs
      - mission_time_s
      - flight_time_s
      - hover_charge_time_s
      - final_recharge_s
      - distance_m
      - max_trip_distance_m
      - decoding
      - model
      title: RouteResponse
      type: object
    SiteOut:
      properties:
        id:
          description: '`base` for the base, else the request''s `chargers[k-1].id`'
          title: Id
          type: string
        index:
          description: 'its route index: 0 for the base, -(k+1) for site k >= 1'
          title: Index
          type: integer
        pads:
          title: Pads
          type: integer
        x:
          description: metres east of the base
          title: X
          type: number
        y:
          description: metres north of the base
          title: Y
          type: number
        lat:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Lat
        lon:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Lon
      required:
      - id
      - index
      - pads
      - x
      - y
      title: SiteOut
      type: object
    TimelineOut:
      properties:
        uav:
          title: Uav
          type: string
        kind:
          enum:
          - flight
          - wait
          - charge
          title: Kind
          type: string
        trip:
          description: index into the UAV's `trips`
          title: Trip
          type: integer
        start_s:
          title: Start S
          type: number
        end_s:
          title: End S
          type: number
        pad:
          anyOf:
          - type: integer
          - type: 'null'
          default: null
          description: 'charge: the pad used (0-based, within its site)'
          title: Pad
        site:
          anyOf:
          - type: string
          - type: 'null'
          default: null
          description: 'with `chargers`: the site a flight lands at, a wait or a charge happens at'
          title: Site
      required:
      - uav
      - kind
      - trip
      - start_s
      - end_s
      title: TimelineOut
      type: object
    TripOut:
      properties:
        points:
          items:
            type: integer
          title: Points
          type: array
        distance_m:
          title: Distance M
          type: number
        flight_s:
          title: Flight S
          type: number
        soc_at_return:
          title: Soc At Return
          type: number
        hover_charge_s:
          title: Hover Charge S
          type: number
      required:
      - points
      - distance_m
      - flight_s
      - soc_at_return
      - hover_charge_s
      title: TripOut
      type: object
    UavSpec:
      additionalProperties: false
      description: UAV parameters; every field defaults to PROBLEM.md section 2.
      properties:
        speed_mps:
          default: 10.0
          title: Speed Mps
          type: number
        battery_wh:
          default: 43.8
          title: Battery Wh
          type: number
        soc_min:
          default: 0.2
          title: Soc Min
          type: number
        mass_kg:
          default: 1.0
          title: Mass Kg
          type: number
        air_density:
          default: 1.225
          title: Air Density
          type: number
        rotor_radius_m:
          default: 0.25
          title: Rotor Radius M
          type: number
        rotor_solidity:
          default: 0.0998
          title: Rotor Solidity
          type: number
        profile_drag_coef:
          default: 0.012
          title: Profile Drag Coef
          type: number
        blade_angular_velocity:
          default: 400.0
          title: Blade Angular Velocity
          type: number
        induced_power_factor:
          default: 0.05
          title: Induced Power Factor
          type: number
        fuselage_flat_plate_m2:
          default: 0.0079
          title: Fuselage Flat Plate M2
          type: number
        flight_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Flight Power W
        hover_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Hover Power W
      title: UavSpec
      type: object
    XYChargingSite:
      additionalProperties: false
      description: A charging site in the local metric frame (x east, y north, metres).
      properties:
        id:
          description: unique among the sites; not `base`
          maxLength: 200
          minLength: 1
          title: Id
          type: string
        pads:
          default: 1
          description: UAVs charged at once at this site
          maximum: 1000
          minimum: 1
          title: Pads
          type: integer
        tx_power_dbw:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Tx Power Dbw
        tx_gain_dbi:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Tx Gain Dbi
        rx_gain_dbi:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Rx Gain Dbi
        frequency_hz:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Frequency Hz
        rf_dc_efficiency:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Rf Dc Efficiency
        activation_power_dbw:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Activation Power Dbw
        hover_height_m:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Hover Height M
        max_charge_power_w:
          anyOf:
          - type: number
          - type: 'null'
          default: null
          title: Max Charge Power W
        x:
          title: X
          type: number
        y:
          title: Y
          type: number
      required:
      - id
      - x
      - y
      title: XYChargingSite
      type: object
    XYPoint:
      additionalProperties: false
      description: 'A point in the local metric frame: x east, y north, metres.'
      properties:
        x:
          title: X
          type: number
        y:
          title: Y
          type: number
        id:
          anyOf:
          - maxLength: 200
            type: string
          - type: 'null'
          default: null
          title: Id
        hover_s:
          default: 0.0
          description: task hover time at this point, seconds at hover power P(0) (PROBLEM.md section
            6)
          maximum: 86400.0
          minimum: 0.0
          title: Hover S
          type: number
      required:
      - x
      - y
      title: XYPoint
      type: object
    XYStart:
      additionalProperties: false
      description: Where the UAV is now in the local metric frame, and its state of charge in (0, 1].
      properties:
        x:
          title: X
          type: number
        y:
          title: Y
          type: number
        soc:
          exclusiveMinimum: 0.0
          maximum: 1.0
          title: Soc
          type: number
      required:
      - x
      - y
      - soc
      title: XYStart
      type: object
  securitySchemes:
    HTTPBearer:
      type: http
      description: 'Only when the server is configured with UAV_ROUTE_API_KEY(_FILE): `Authorization:
        Bearer <key>`.'
      scheme: bearer
