from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Method(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    METHOD_UNSPECIFIED: _ClassVar[Method]
    METHOD_CPS: _ClassVar[Method]
    METHOD_CPS_FIXED: _ClassVar[Method]
    METHOD_CAPTURE_POINT: _ClassVar[Method]
    METHOD_PROCEDURAL: _ClassVar[Method]

class PlanStatus(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    PLAN_STATUS_UNSPECIFIED: _ClassVar[PlanStatus]
    PLAN_STATUS_FEASIBLE: _ClassVar[PlanStatus]
    PLAN_STATUS_FALLBACK: _ClassVar[PlanStatus]
    PLAN_STATUS_CAPTURED: _ClassVar[PlanStatus]
    PLAN_STATUS_NONE: _ClassVar[PlanStatus]

class Foot(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    FOOT_UNSPECIFIED: _ClassVar[Foot]
    FOOT_LEFT: _ClassVar[Foot]
    FOOT_RIGHT: _ClassVar[Foot]

class SceneKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SCENE_KIND_UNSPECIFIED: _ClassVar[SceneKind]
    SCENE_KIND_FULL: _ClassVar[SceneKind]
    SCENE_KIND_UPDATE: _ClassVar[SceneKind]
METHOD_UNSPECIFIED: Method
METHOD_CPS: Method
METHOD_CPS_FIXED: Method
METHOD_CAPTURE_POINT: Method
METHOD_PROCEDURAL: Method
PLAN_STATUS_UNSPECIFIED: PlanStatus
PLAN_STATUS_FEASIBLE: PlanStatus
PLAN_STATUS_FALLBACK: PlanStatus
PLAN_STATUS_CAPTURED: PlanStatus
PLAN_STATUS_NONE: PlanStatus
FOOT_UNSPECIFIED: Foot
FOOT_LEFT: Foot
FOOT_RIGHT: Foot
SCENE_KIND_UNSPECIFIED: SceneKind
SCENE_KIND_FULL: SceneKind
SCENE_KIND_UPDATE: SceneKind

class FootState(_message.Message):
    __slots__ = ("position", "yaw", "in_contact", "roll")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    YAW_FIELD_NUMBER: _ClassVar[int]
    IN_CONTACT_FIELD_NUMBER: _ClassVar[int]
    ROLL_FIELD_NUMBER: _ClassVar[int]
    position: _containers.RepeatedScalarFieldContainer[float]
    yaw: float
    in_contact: bool
    roll: float
    def __init__(self, position: _Optional[_Iterable[float]] = ..., yaw: _Optional[float] = ..., in_contact: _Optional[bool] = ..., roll: _Optional[float] = ...) -> None: ...

class StepPlan(_message.Message):
    __slots__ = ("status", "swing_foot", "landing", "duration_s", "alpha", "omega_i", "region_index")
    STATUS_FIELD_NUMBER: _ClassVar[int]
    SWING_FOOT_FIELD_NUMBER: _ClassVar[int]
    LANDING_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    ALPHA_FIELD_NUMBER: _ClassVar[int]
    OMEGA_I_FIELD_NUMBER: _ClassVar[int]
    REGION_INDEX_FIELD_NUMBER: _ClassVar[int]
    status: PlanStatus
    swing_foot: Foot
    landing: _containers.RepeatedScalarFieldContainer[float]
    duration_s: float
    alpha: float
    omega_i: float
    region_index: int
    def __init__(self, status: _Optional[_Union[PlanStatus, str]] = ..., swing_foot: _Optional[_Union[Foot, str]] = ..., landing: _Optional[_Iterable[float]] = ..., duration_s: _Optional[float] = ..., alpha: _Optional[float] = ..., omega_i: _Optional[float] = ..., region_index: _Optional[int] = ...) -> None: ...

class AvatarState(_message.Message):
    __slots__ = ("user", "session_id", "sequence", "tracking_time_s", "send_time_s", "method", "root_position", "root_orientation", "joint_angles", "segment_positions", "segment_orientations", "left_foot", "right_foot", "com_tracked", "com_body", "zmp", "support_polygon", "plan", "metrics", "sample_time_s")
    class MetricsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    USER_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    TRACKING_TIME_S_FIELD_NUMBER: _ClassVar[int]
    SEND_TIME_S_FIELD_NUMBER: _ClassVar[int]
    METHOD_FIELD_NUMBER: _ClassVar[int]
    ROOT_POSITION_FIELD_NUMBER: _ClassVar[int]
    ROOT_ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    JOINT_ANGLES_FIELD_NUMBER: _ClassVar[int]
    SEGMENT_POSITIONS_FIELD_NUMBER: _ClassVar[int]
    SEGMENT_ORIENTATIONS_FIELD_NUMBER: _ClassVar[int]
    LEFT_FOOT_FIELD_NUMBER: _ClassVar[int]
    RIGHT_FOOT_FIELD_NUMBER: _ClassVar[int]
    COM_TRACKED_FIELD_NUMBER: _ClassVar[int]
    COM_BODY_FIELD_NUMBER: _ClassVar[int]
    ZMP_FIELD_NUMBER: _ClassVar[int]
    SUPPORT_POLYGON_FIELD_NUMBER: _ClassVar[int]
    PLAN_FIELD_NUMBER: _ClassVar[int]
    METRICS_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_TIME_S_FIELD_NUMBER: _ClassVar[int]
    user: str
    session_id: str
    sequence: int
    tracking_time_s: float
    send_time_s: float
    method: Method
    root_position: _containers.RepeatedScalarFieldContainer[float]
    root_orientation: _containers.RepeatedScalarFieldContainer[float]
    joint_angles: _containers.RepeatedScalarFieldContainer[float]
    segment_positions: _containers.RepeatedScalarFieldContainer[float]
    segment_orientations: _containers.RepeatedScalarFieldContainer[float]
    left_foot: FootState
    right_foot: FootState
    com_tracked: _containers.RepeatedScalarFieldContainer[float]
    com_body: _containers.RepeatedScalarFieldContainer[float]
    zmp: _containers.RepeatedScalarFieldContainer[float]
    support_polygon: _containers.RepeatedScalarFieldContainer[float]
    plan: StepPlan
    metrics: _containers.ScalarMap[str, float]
    sample_time_s: float
    def __init__(self, user: _Optional[str] = ..., session_id: _Optional[str] = ..., sequence: _Optional[int] = ..., tracking_time_s: _Optional[float] = ..., send_time_s: _Optional[float] = ..., method: _Optional[_Union[Method, str]] = ..., root_position: _Optional[_Iterable[float]] = ..., root_orientation: _Optional[_Iterable[float]] = ..., joint_angles: _Optional[_Iterable[float]] = ..., segment_positions: _Optional[_Iterable[float]] = ..., segment_orientations: _Optional[_Iterable[float]] = ..., left_foot: _Optional[_Union[FootState, _Mapping]] = ..., right_foot: _Optional[_Union[FootState, _Mapping]] = ..., com_tracked: _Optional[_Iterable[float]] = ..., com_body: _Optional[_Iterable[float]] = ..., zmp: _Optional[_Iterable[float]] = ..., support_polygon: _Optional[_Iterable[float]] = ..., plan: _Optional[_Union[StepPlan, _Mapping]] = ..., metrics: _Optional[_Mapping[str, float]] = ..., sample_time_s: _Optional[float] = ...) -> None: ...

class Skeleton(_message.Message):
    __slots__ = ("user", "session_id", "segment_names", "parents", "distal_offsets", "radii", "lengths", "masses", "joint_names", "height_m", "mass_kg", "colour")
    USER_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEGMENT_NAMES_FIELD_NUMBER: _ClassVar[int]
    PARENTS_FIELD_NUMBER: _ClassVar[int]
    DISTAL_OFFSETS_FIELD_NUMBER: _ClassVar[int]
    RADII_FIELD_NUMBER: _ClassVar[int]
    LENGTHS_FIELD_NUMBER: _ClassVar[int]
    MASSES_FIELD_NUMBER: _ClassVar[int]
    JOINT_NAMES_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    MASS_KG_FIELD_NUMBER: _ClassVar[int]
    COLOUR_FIELD_NUMBER: _ClassVar[int]
    user: str
    session_id: str
    segment_names: _containers.RepeatedScalarFieldContainer[str]
    parents: _containers.RepeatedScalarFieldContainer[int]
    distal_offsets: _containers.RepeatedScalarFieldContainer[float]
    radii: _containers.RepeatedScalarFieldContainer[float]
    lengths: _containers.RepeatedScalarFieldContainer[float]
    masses: _containers.RepeatedScalarFieldContainer[float]
    joint_names: _containers.RepeatedScalarFieldContainer[str]
    height_m: float
    mass_kg: float
    colour: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, user: _Optional[str] = ..., session_id: _Optional[str] = ..., segment_names: _Optional[_Iterable[str]] = ..., parents: _Optional[_Iterable[int]] = ..., distal_offsets: _Optional[_Iterable[float]] = ..., radii: _Optional[_Iterable[float]] = ..., lengths: _Optional[_Iterable[float]] = ..., masses: _Optional[_Iterable[float]] = ..., joint_names: _Optional[_Iterable[str]] = ..., height_m: _Optional[float] = ..., mass_kg: _Optional[float] = ..., colour: _Optional[_Iterable[float]] = ...) -> None: ...

class Heartbeat(_message.Message):
    __slots__ = ("user", "session_id", "send_time_s")
    USER_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEND_TIME_S_FIELD_NUMBER: _ClassVar[int]
    user: str
    session_id: str
    send_time_s: float
    def __init__(self, user: _Optional[str] = ..., session_id: _Optional[str] = ..., send_time_s: _Optional[float] = ...) -> None: ...

class ClientMessage(_message.Message):
    __slots__ = ("state", "skeleton", "heartbeat")
    STATE_FIELD_NUMBER: _ClassVar[int]
    SKELETON_FIELD_NUMBER: _ClassVar[int]
    HEARTBEAT_FIELD_NUMBER: _ClassVar[int]
    state: AvatarState
    skeleton: Skeleton
    heartbeat: Heartbeat
    def __init__(self, state: _Optional[_Union[AvatarState, _Mapping]] = ..., skeleton: _Optional[_Union[Skeleton, _Mapping]] = ..., heartbeat: _Optional[_Union[Heartbeat, _Mapping]] = ...) -> None: ...

class SkeletonRequest(_message.Message):
    __slots__ = ("user", "session_id")
    USER_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    user: str
    session_id: str
    def __init__(self, user: _Optional[str] = ..., session_id: _Optional[str] = ...) -> None: ...

class Rejection(_message.Message):
    __slots__ = ("reason", "detail")
    REASON_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    reason: str
    detail: str
    def __init__(self, reason: _Optional[str] = ..., detail: _Optional[str] = ...) -> None: ...

class ServerMessage(_message.Message):
    __slots__ = ("skeleton_request", "rejection")
    SKELETON_REQUEST_FIELD_NUMBER: _ClassVar[int]
    REJECTION_FIELD_NUMBER: _ClassVar[int]
    skeleton_request: SkeletonRequest
    rejection: Rejection
    def __init__(self, skeleton_request: _Optional[_Union[SkeletonRequest, _Mapping]] = ..., rejection: _Optional[_Union[Rejection, _Mapping]] = ...) -> None: ...

class SceneState(_message.Message):
    __slots__ = ("server_time_s", "sequence", "avatars", "skeletons", "removed", "kind", "keyframe")
    SERVER_TIME_S_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    AVATARS_FIELD_NUMBER: _ClassVar[int]
    SKELETONS_FIELD_NUMBER: _ClassVar[int]
    REMOVED_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    KEYFRAME_FIELD_NUMBER: _ClassVar[int]
    server_time_s: float
    sequence: int
    avatars: _containers.RepeatedCompositeFieldContainer[AvatarState]
    skeletons: _containers.RepeatedCompositeFieldContainer[Skeleton]
    removed: _containers.RepeatedScalarFieldContainer[str]
    kind: SceneKind
    keyframe: bool
    def __init__(self, server_time_s: _Optional[float] = ..., sequence: _Optional[int] = ..., avatars: _Optional[_Iterable[_Union[AvatarState, _Mapping]]] = ..., skeletons: _Optional[_Iterable[_Union[Skeleton, _Mapping]]] = ..., removed: _Optional[_Iterable[str]] = ..., kind: _Optional[_Union[SceneKind, str]] = ..., keyframe: _Optional[bool] = ...) -> None: ...

class RecordingHeader(_message.Message):
    __slots__ = ("magic", "schema", "schema_version", "created_time_s", "producer")
    MAGIC_FIELD_NUMBER: _ClassVar[int]
    SCHEMA_FIELD_NUMBER: _ClassVar[int]
    SCHEMA_VERSION_FIELD_NUMBER: _ClassVar[int]
    CREATED_TIME_S_FIELD_NUMBER: _ClassVar[int]
    PRODUCER_FIELD_NUMBER: _ClassVar[int]
    magic: str
    schema: str
    schema_version: int
    created_time_s: float
    producer: str
    def __init__(self, magic: _Optional[str] = ..., schema: _Optional[str] = ..., schema_version: _Optional[int] = ..., created_time_s: _Optional[float] = ..., producer: _Optional[str] = ...) -> None: ...

class ProbeRequest(_message.Message):
    __slots__ = ("include_sessions",)
    INCLUDE_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    include_sessions: bool
    def __init__(self, include_sessions: _Optional[bool] = ...) -> None: ...

class LatencyStats(_message.Message):
    __slots__ = ("samples", "p50_ms", "p99_ms", "max_ms")
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    P50_MS_FIELD_NUMBER: _ClassVar[int]
    P99_MS_FIELD_NUMBER: _ClassVar[int]
    MAX_MS_FIELD_NUMBER: _ClassVar[int]
    samples: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    def __init__(self, samples: _Optional[int] = ..., p50_ms: _Optional[float] = ..., p99_ms: _Optional[float] = ..., max_ms: _Optional[float] = ...) -> None: ...

class AvatarStats(_message.Message):
    __slots__ = ("user", "session_id", "rate_hz", "age_s", "accepted", "has_skeleton")
    USER_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    AGE_S_FIELD_NUMBER: _ClassVar[int]
    ACCEPTED_FIELD_NUMBER: _ClassVar[int]
    HAS_SKELETON_FIELD_NUMBER: _ClassVar[int]
    user: str
    session_id: str
    rate_hz: float
    age_s: float
    accepted: int
    has_skeleton: bool
    def __init__(self, user: _Optional[str] = ..., session_id: _Optional[str] = ..., rate_hz: _Optional[float] = ..., age_s: _Optional[float] = ..., accepted: _Optional[int] = ..., has_skeleton: _Optional[bool] = ...) -> None: ...

class ProbeReply(_message.Message):
    __slots__ = ("server_time_s", "uptime_s", "avatars", "rejected", "ingest_latency", "scenes_published", "updates_published", "accepted", "curve", "scene_rate_hz", "timeout_s", "viewers")
    class RejectedEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    SERVER_TIME_S_FIELD_NUMBER: _ClassVar[int]
    UPTIME_S_FIELD_NUMBER: _ClassVar[int]
    AVATARS_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    INGEST_LATENCY_FIELD_NUMBER: _ClassVar[int]
    SCENES_PUBLISHED_FIELD_NUMBER: _ClassVar[int]
    UPDATES_PUBLISHED_FIELD_NUMBER: _ClassVar[int]
    ACCEPTED_FIELD_NUMBER: _ClassVar[int]
    CURVE_FIELD_NUMBER: _ClassVar[int]
    SCENE_RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    TIMEOUT_S_FIELD_NUMBER: _ClassVar[int]
    VIEWERS_FIELD_NUMBER: _ClassVar[int]
    server_time_s: float
    uptime_s: float
    avatars: _containers.RepeatedCompositeFieldContainer[AvatarStats]
    rejected: _containers.ScalarMap[str, int]
    ingest_latency: LatencyStats
    scenes_published: int
    updates_published: int
    accepted: int
    curve: bool
    scene_rate_hz: float
    timeout_s: float
    viewers: int
    def __init__(self, server_time_s: _Optional[float] = ..., uptime_s: _Optional[float] = ..., avatars: _Optional[_Iterable[_Union[AvatarStats, _Mapping]]] = ..., rejected: _Optional[_Mapping[str, int]] = ..., ingest_latency: _Optional[_Union[LatencyStats, _Mapping]] = ..., scenes_published: _Optional[int] = ..., updates_published: _Optional[int] = ..., accepted: _Optional[int] = ..., curve: _Optional[bool] = ..., scene_rate_hz: _Optional[float] = ..., timeout_s: _Optional[float] = ..., viewers: _Optional[int] = ...) -> None: ...

class ControlRequest(_message.Message):
    __slots__ = ("probe",)
    PROBE_FIELD_NUMBER: _ClassVar[int]
    probe: ProbeRequest
    def __init__(self, probe: _Optional[_Union[ProbeRequest, _Mapping]] = ...) -> None: ...

class ControlReply(_message.Message):
    __slots__ = ("probe", "rejection")
    PROBE_FIELD_NUMBER: _ClassVar[int]
    REJECTION_FIELD_NUMBER: _ClassVar[int]
    probe: ProbeReply
    rejection: Rejection
    def __init__(self, probe: _Optional[_Union[ProbeReply, _Mapping]] = ..., rejection: _Optional[_Union[Rejection, _Mapping]] = ...) -> None: ...

class FootStateView(_message.Message):
    __slots__ = ("position", "yaw", "in_contact", "roll")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    YAW_FIELD_NUMBER: _ClassVar[int]
    IN_CONTACT_FIELD_NUMBER: _ClassVar[int]
    ROLL_FIELD_NUMBER: _ClassVar[int]
    position: bytes
    yaw: float
    in_contact: bool
    roll: float
    def __init__(self, position: _Optional[bytes] = ..., yaw: _Optional[float] = ..., in_contact: _Optional[bool] = ..., roll: _Optional[float] = ...) -> None: ...

class StepPlanView(_message.Message):
    __slots__ = ("status", "swing_foot", "landing", "duration_s", "alpha", "omega_i", "region_index")
    STATUS_FIELD_NUMBER: _ClassVar[int]
    SWING_FOOT_FIELD_NUMBER: _ClassVar[int]
    LANDING_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    ALPHA_FIELD_NUMBER: _ClassVar[int]
    OMEGA_I_FIELD_NUMBER: _ClassVar[int]
    REGION_INDEX_FIELD_NUMBER: _ClassVar[int]
    status: PlanStatus
    swing_foot: Foot
    landing: bytes
    duration_s: float
    alpha: float
    omega_i: float
    region_index: int
    def __init__(self, status: _Optional[_Union[PlanStatus, str]] = ..., swing_foot: _Optional[_Union[Foot, str]] = ..., landing: _Optional[bytes] = ..., duration_s: _Optional[float] = ..., alpha: _Optional[float] = ..., omega_i: _Optional[float] = ..., region_index: _Optional[int] = ...) -> None: ...

class AvatarStateView(_message.Message):
    __slots__ = ("user", "session_id", "sequence", "tracking_time_s", "send_time_s", "method", "root_position", "root_orientation", "joint_angles", "segment_positions", "segment_orientations", "left_foot", "right_foot", "com_tracked", "com_body", "zmp", "support_polygon", "plan", "metrics", "sample_time_s")
    USER_FIELD_NUMBER: _ClassVar[int]
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    TRACKING_TIME_S_FIELD_NUMBER: _ClassVar[int]
    SEND_TIME_S_FIELD_NUMBER: _ClassVar[int]
    METHOD_FIELD_NUMBER: _ClassVar[int]
    ROOT_POSITION_FIELD_NUMBER: _ClassVar[int]
    ROOT_ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    JOINT_ANGLES_FIELD_NUMBER: _ClassVar[int]
    SEGMENT_POSITIONS_FIELD_NUMBER: _ClassVar[int]
    SEGMENT_ORIENTATIONS_FIELD_NUMBER: _ClassVar[int]
    LEFT_FOOT_FIELD_NUMBER: _ClassVar[int]
    RIGHT_FOOT_FIELD_NUMBER: _ClassVar[int]
    COM_TRACKED_FIELD_NUMBER: _ClassVar[int]
    COM_BODY_FIELD_NUMBER: _ClassVar[int]
    ZMP_FIELD_NUMBER: _ClassVar[int]
    SUPPORT_POLYGON_FIELD_NUMBER: _ClassVar[int]
    PLAN_FIELD_NUMBER: _ClassVar[int]
    METRICS_FIELD_NUMBER: _ClassVar[int]
    SAMPLE_TIME_S_FIELD_NUMBER: _ClassVar[int]
    user: str
    session_id: str
    sequence: int
    tracking_time_s: float
    send_time_s: float
    method: Method
    root_position: bytes
    root_orientation: bytes
    joint_angles: bytes
    segment_positions: bytes
    segment_orientations: bytes
    left_foot: FootStateView
    right_foot: FootStateView
    com_tracked: bytes
    com_body: bytes
    zmp: bytes
    support_polygon: bytes
    plan: StepPlanView
    metrics: _containers.RepeatedCompositeFieldContainer[MetricView]
    sample_time_s: float
    def __init__(self, user: _Optional[str] = ..., session_id: _Optional[str] = ..., sequence: _Optional[int] = ..., tracking_time_s: _Optional[float] = ..., send_time_s: _Optional[float] = ..., method: _Optional[_Union[Method, str]] = ..., root_position: _Optional[bytes] = ..., root_orientation: _Optional[bytes] = ..., joint_angles: _Optional[bytes] = ..., segment_positions: _Optional[bytes] = ..., segment_orientations: _Optional[bytes] = ..., left_foot: _Optional[_Union[FootStateView, _Mapping]] = ..., right_foot: _Optional[_Union[FootStateView, _Mapping]] = ..., com_tracked: _Optional[bytes] = ..., com_body: _Optional[bytes] = ..., zmp: _Optional[bytes] = ..., support_polygon: _Optional[bytes] = ..., plan: _Optional[_Union[StepPlanView, _Mapping]] = ..., metrics: _Optional[_Iterable[_Union[MetricView, _Mapping]]] = ..., sample_time_s: _Optional[float] = ...) -> None: ...

class MetricView(_message.Message):
    __slots__ = ("key", "value")
    KEY_FIELD_NUMBER: _ClassVar[int]
    VALUE_FIELD_NUMBER: _ClassVar[int]
    key: str
    value: float
    def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...

class ClientMessageView(_message.Message):
    __slots__ = ("state", "skeleton", "heartbeat")
    STATE_FIELD_NUMBER: _ClassVar[int]
    SKELETON_FIELD_NUMBER: _ClassVar[int]
    HEARTBEAT_FIELD_NUMBER: _ClassVar[int]
    state: AvatarStateView
    skeleton: Skeleton
    heartbeat: Heartbeat
    def __init__(self, state: _Optional[_Union[AvatarStateView, _Mapping]] = ..., skeleton: _Optional[_Union[Skeleton, _Mapping]] = ..., heartbeat: _Optional[_Union[Heartbeat, _Mapping]] = ...) -> None: ...

class SceneStateView(_message.Message):
    __slots__ = ("server_time_s", "sequence", "avatars", "skeletons", "removed", "kind", "keyframe")
    SERVER_TIME_S_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    AVATARS_FIELD_NUMBER: _ClassVar[int]
    SKELETONS_FIELD_NUMBER: _ClassVar[int]
    REMOVED_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    KEYFRAME_FIELD_NUMBER: _ClassVar[int]
    server_time_s: float
    sequence: int
    avatars: _containers.RepeatedCompositeFieldContainer[AvatarStateView]
    skeletons: _containers.RepeatedCompositeFieldContainer[Skeleton]
    removed: _containers.RepeatedScalarFieldContainer[str]
    kind: SceneKind
    keyframe: bool
    def __init__(self, server_time_s: _Optional[float] = ..., sequence: _Optional[int] = ..., avatars: _Optional[_Iterable[_Union[AvatarStateView, _Mapping]]] = ..., skeletons: _Optional[_Iterable[_Union[Skeleton, _Mapping]]] = ..., removed: _Optional[_Iterable[str]] = ..., kind: _Optional[_Union[SceneKind, str]] = ..., keyframe: _Optional[bool] = ...) -> None: ...
