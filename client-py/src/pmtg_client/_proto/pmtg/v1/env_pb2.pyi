from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class DataType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    DATA_TYPE_UNSPECIFIED: _ClassVar[DataType]
    DATA_TYPE_FLOAT32: _ClassVar[DataType]

class ConfigType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CONFIG_TYPE_UNSPECIFIED: _ClassVar[ConfigType]
    CONFIG_TYPE_NUMBER: _ClassVar[ConfigType]
    CONFIG_TYPE_INTEGER: _ClassVar[ConfigType]
    CONFIG_TYPE_CHOICE: _ClassVar[ConfigType]
    CONFIG_TYPE_BOOL: _ClassVar[ConfigType]

class AutoresetMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    AUTORESET_MODE_UNSPECIFIED: _ClassVar[AutoresetMode]
    AUTORESET_MODE_NEXT_STEP: _ClassVar[AutoresetMode]
    AUTORESET_MODE_SAME_STEP: _ClassVar[AutoresetMode]
    AUTORESET_MODE_DISABLED: _ClassVar[AutoresetMode]

class PolicyOutput(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    POLICY_OUTPUT_UNSPECIFIED: _ClassVar[PolicyOutput]
    POLICY_OUTPUT_CLIP: _ClassVar[PolicyOutput]
    POLICY_OUTPUT_TANH: _ClassVar[PolicyOutput]

class Activation(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ACTIVATION_UNSPECIFIED: _ClassVar[Activation]
    ACTIVATION_TANH: _ClassVar[Activation]
    ACTIVATION_RELU: _ClassVar[Activation]
DATA_TYPE_UNSPECIFIED: DataType
DATA_TYPE_FLOAT32: DataType
CONFIG_TYPE_UNSPECIFIED: ConfigType
CONFIG_TYPE_NUMBER: ConfigType
CONFIG_TYPE_INTEGER: ConfigType
CONFIG_TYPE_CHOICE: ConfigType
CONFIG_TYPE_BOOL: ConfigType
AUTORESET_MODE_UNSPECIFIED: AutoresetMode
AUTORESET_MODE_NEXT_STEP: AutoresetMode
AUTORESET_MODE_SAME_STEP: AutoresetMode
AUTORESET_MODE_DISABLED: AutoresetMode
POLICY_OUTPUT_UNSPECIFIED: PolicyOutput
POLICY_OUTPUT_CLIP: PolicyOutput
POLICY_OUTPUT_TANH: PolicyOutput
ACTIVATION_UNSPECIFIED: Activation
ACTIVATION_TANH: Activation
ACTIVATION_RELU: Activation

class TensorSpec(_message.Message):
    __slots__ = ("name", "shape", "dtype", "low", "high", "element_names")
    NAME_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    DTYPE_FIELD_NUMBER: _ClassVar[int]
    LOW_FIELD_NUMBER: _ClassVar[int]
    HIGH_FIELD_NUMBER: _ClassVar[int]
    ELEMENT_NAMES_FIELD_NUMBER: _ClassVar[int]
    name: str
    shape: _containers.RepeatedScalarFieldContainer[int]
    dtype: DataType
    low: _containers.RepeatedScalarFieldContainer[float]
    high: _containers.RepeatedScalarFieldContainer[float]
    element_names: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, name: _Optional[str] = ..., shape: _Optional[_Iterable[int]] = ..., dtype: _Optional[_Union[DataType, str]] = ..., low: _Optional[_Iterable[float]] = ..., high: _Optional[_Iterable[float]] = ..., element_names: _Optional[_Iterable[str]] = ...) -> None: ...

class ConfigValue(_message.Message):
    __slots__ = ("number", "integer", "text", "flag")
    NUMBER_FIELD_NUMBER: _ClassVar[int]
    INTEGER_FIELD_NUMBER: _ClassVar[int]
    TEXT_FIELD_NUMBER: _ClassVar[int]
    FLAG_FIELD_NUMBER: _ClassVar[int]
    number: float
    integer: int
    text: str
    flag: bool
    def __init__(self, number: _Optional[float] = ..., integer: _Optional[int] = ..., text: _Optional[str] = ..., flag: _Optional[bool] = ...) -> None: ...

class ConfigKeySpec(_message.Message):
    __slots__ = ("name", "description", "type", "default_value", "min", "max", "choices", "per_episode")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_VALUE_FIELD_NUMBER: _ClassVar[int]
    MIN_FIELD_NUMBER: _ClassVar[int]
    MAX_FIELD_NUMBER: _ClassVar[int]
    CHOICES_FIELD_NUMBER: _ClassVar[int]
    PER_EPISODE_FIELD_NUMBER: _ClassVar[int]
    name: str
    description: str
    type: ConfigType
    default_value: ConfigValue
    min: float
    max: float
    choices: _containers.RepeatedScalarFieldContainer[str]
    per_episode: bool
    def __init__(self, name: _Optional[str] = ..., description: _Optional[str] = ..., type: _Optional[_Union[ConfigType, str]] = ..., default_value: _Optional[_Union[ConfigValue, _Mapping]] = ..., min: _Optional[float] = ..., max: _Optional[float] = ..., choices: _Optional[_Iterable[str]] = ..., per_episode: _Optional[bool] = ...) -> None: ...

class EnvSpec(_message.Message):
    __slots__ = ("observation", "action", "info_keys", "max_episode_steps", "control_dt")
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    INFO_KEYS_FIELD_NUMBER: _ClassVar[int]
    MAX_EPISODE_STEPS_FIELD_NUMBER: _ClassVar[int]
    CONTROL_DT_FIELD_NUMBER: _ClassVar[int]
    observation: TensorSpec
    action: TensorSpec
    info_keys: _containers.RepeatedScalarFieldContainer[str]
    max_episode_steps: int
    control_dt: float
    def __init__(self, observation: _Optional[_Union[TensorSpec, _Mapping]] = ..., action: _Optional[_Union[TensorSpec, _Mapping]] = ..., info_keys: _Optional[_Iterable[str]] = ..., max_episode_steps: _Optional[int] = ..., control_dt: _Optional[float] = ...) -> None: ...

class EnvDescription(_message.Message):
    __slots__ = ("id", "description", "config_keys", "default_spec")
    ID_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    CONFIG_KEYS_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_SPEC_FIELD_NUMBER: _ClassVar[int]
    id: str
    description: str
    config_keys: _containers.RepeatedCompositeFieldContainer[ConfigKeySpec]
    default_spec: EnvSpec
    def __init__(self, id: _Optional[str] = ..., description: _Optional[str] = ..., config_keys: _Optional[_Iterable[_Union[ConfigKeySpec, _Mapping]]] = ..., default_spec: _Optional[_Union[EnvSpec, _Mapping]] = ...) -> None: ...

class GetServerInfoRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class GetServerInfoResponse(_message.Message):
    __slots__ = ("protocol_version", "server_version", "max_sessions", "max_envs_per_session", "idle_timeout_seconds", "open_sessions", "max_message_bytes", "auth_required", "max_rollouts_per_call", "running_episodes")
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    SERVER_VERSION_FIELD_NUMBER: _ClassVar[int]
    MAX_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    MAX_ENVS_PER_SESSION_FIELD_NUMBER: _ClassVar[int]
    IDLE_TIMEOUT_SECONDS_FIELD_NUMBER: _ClassVar[int]
    OPEN_SESSIONS_FIELD_NUMBER: _ClassVar[int]
    MAX_MESSAGE_BYTES_FIELD_NUMBER: _ClassVar[int]
    AUTH_REQUIRED_FIELD_NUMBER: _ClassVar[int]
    MAX_ROLLOUTS_PER_CALL_FIELD_NUMBER: _ClassVar[int]
    RUNNING_EPISODES_FIELD_NUMBER: _ClassVar[int]
    protocol_version: str
    server_version: str
    max_sessions: int
    max_envs_per_session: int
    idle_timeout_seconds: float
    open_sessions: int
    max_message_bytes: int
    auth_required: bool
    max_rollouts_per_call: int
    running_episodes: int
    def __init__(self, protocol_version: _Optional[str] = ..., server_version: _Optional[str] = ..., max_sessions: _Optional[int] = ..., max_envs_per_session: _Optional[int] = ..., idle_timeout_seconds: _Optional[float] = ..., open_sessions: _Optional[int] = ..., max_message_bytes: _Optional[int] = ..., auth_required: _Optional[bool] = ..., max_rollouts_per_call: _Optional[int] = ..., running_episodes: _Optional[int] = ...) -> None: ...

class ListEnvsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListEnvsResponse(_message.Message):
    __slots__ = ("envs",)
    ENVS_FIELD_NUMBER: _ClassVar[int]
    envs: _containers.RepeatedCompositeFieldContainer[EnvDescription]
    def __init__(self, envs: _Optional[_Iterable[_Union[EnvDescription, _Mapping]]] = ...) -> None: ...

class DescribeEnvRequest(_message.Message):
    __slots__ = ("env_id", "config")
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    ENV_ID_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    env_id: str
    config: _containers.MessageMap[str, ConfigValue]
    def __init__(self, env_id: _Optional[str] = ..., config: _Optional[_Mapping[str, ConfigValue]] = ...) -> None: ...

class DescribeEnvResponse(_message.Message):
    __slots__ = ("spec", "config")
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    SPEC_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    spec: EnvSpec
    config: _containers.MessageMap[str, ConfigValue]
    def __init__(self, spec: _Optional[_Union[EnvSpec, _Mapping]] = ..., config: _Optional[_Mapping[str, ConfigValue]] = ...) -> None: ...

class CreateSessionRequest(_message.Message):
    __slots__ = ("env_id", "config", "num_envs", "seed", "seeds", "autoreset_mode", "client_protocol_version")
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    ENV_ID_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    NUM_ENVS_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SEEDS_FIELD_NUMBER: _ClassVar[int]
    AUTORESET_MODE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    env_id: str
    config: _containers.MessageMap[str, ConfigValue]
    num_envs: int
    seed: int
    seeds: _containers.RepeatedScalarFieldContainer[int]
    autoreset_mode: AutoresetMode
    client_protocol_version: str
    def __init__(self, env_id: _Optional[str] = ..., config: _Optional[_Mapping[str, ConfigValue]] = ..., num_envs: _Optional[int] = ..., seed: _Optional[int] = ..., seeds: _Optional[_Iterable[int]] = ..., autoreset_mode: _Optional[_Union[AutoresetMode, str]] = ..., client_protocol_version: _Optional[str] = ...) -> None: ...

class CreateSessionResponse(_message.Message):
    __slots__ = ("session_id", "protocol_version", "spec", "num_envs", "autoreset_mode", "config", "seeds")
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    NUM_ENVS_FIELD_NUMBER: _ClassVar[int]
    AUTORESET_MODE_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    SEEDS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    protocol_version: str
    spec: EnvSpec
    num_envs: int
    autoreset_mode: AutoresetMode
    config: _containers.MessageMap[str, ConfigValue]
    seeds: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, session_id: _Optional[str] = ..., protocol_version: _Optional[str] = ..., spec: _Optional[_Union[EnvSpec, _Mapping]] = ..., num_envs: _Optional[int] = ..., autoreset_mode: _Optional[_Union[AutoresetMode, str]] = ..., config: _Optional[_Mapping[str, ConfigValue]] = ..., seeds: _Optional[_Iterable[int]] = ...) -> None: ...

class ResetRequest(_message.Message):
    __slots__ = ("session_id", "seed", "seeds", "reset_mask", "episode_configs")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SEEDS_FIELD_NUMBER: _ClassVar[int]
    RESET_MASK_FIELD_NUMBER: _ClassVar[int]
    EPISODE_CONFIGS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    seed: int
    seeds: _containers.RepeatedScalarFieldContainer[int]
    reset_mask: bytes
    episode_configs: _containers.RepeatedCompositeFieldContainer[EpisodeConfig]
    def __init__(self, session_id: _Optional[str] = ..., seed: _Optional[int] = ..., seeds: _Optional[_Iterable[int]] = ..., reset_mask: _Optional[bytes] = ..., episode_configs: _Optional[_Iterable[_Union[EpisodeConfig, _Mapping]]] = ...) -> None: ...

class EpisodeConfig(_message.Message):
    __slots__ = ("config",)
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    config: _containers.MessageMap[str, ConfigValue]
    def __init__(self, config: _Optional[_Mapping[str, ConfigValue]] = ...) -> None: ...

class ResetResponse(_message.Message):
    __slots__ = ("observations", "infos")
    OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    INFOS_FIELD_NUMBER: _ClassVar[int]
    observations: bytes
    infos: bytes
    def __init__(self, observations: _Optional[bytes] = ..., infos: _Optional[bytes] = ...) -> None: ...

class SaveSnapshotRequest(_message.Message):
    __slots__ = ("session_id", "env_index")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ENV_INDEX_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    env_index: int
    def __init__(self, session_id: _Optional[str] = ..., env_index: _Optional[int] = ...) -> None: ...

class SaveSnapshotResponse(_message.Message):
    __slots__ = ("snapshot", "state_hash", "env_id")
    SNAPSHOT_FIELD_NUMBER: _ClassVar[int]
    STATE_HASH_FIELD_NUMBER: _ClassVar[int]
    ENV_ID_FIELD_NUMBER: _ClassVar[int]
    snapshot: bytes
    state_hash: str
    env_id: str
    def __init__(self, snapshot: _Optional[bytes] = ..., state_hash: _Optional[str] = ..., env_id: _Optional[str] = ...) -> None: ...

class RestoreSnapshotRequest(_message.Message):
    __slots__ = ("snapshot", "client_protocol_version")
    SNAPSHOT_FIELD_NUMBER: _ClassVar[int]
    CLIENT_PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    snapshot: bytes
    client_protocol_version: str
    def __init__(self, snapshot: _Optional[bytes] = ..., client_protocol_version: _Optional[str] = ...) -> None: ...

class RestoreSnapshotResponse(_message.Message):
    __slots__ = ("session", "observations", "infos", "state_hash")
    SESSION_FIELD_NUMBER: _ClassVar[int]
    OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    INFOS_FIELD_NUMBER: _ClassVar[int]
    STATE_HASH_FIELD_NUMBER: _ClassVar[int]
    session: CreateSessionResponse
    observations: bytes
    infos: bytes
    state_hash: str
    def __init__(self, session: _Optional[_Union[CreateSessionResponse, _Mapping]] = ..., observations: _Optional[bytes] = ..., infos: _Optional[bytes] = ..., state_hash: _Optional[str] = ...) -> None: ...

class StepRequest(_message.Message):
    __slots__ = ("session_id", "actions")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ACTIONS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    actions: bytes
    def __init__(self, session_id: _Optional[str] = ..., actions: _Optional[bytes] = ...) -> None: ...

class StepResponse(_message.Message):
    __slots__ = ("observations", "rewards", "terminated", "truncated", "infos", "final_observations", "final_infos")
    OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    REWARDS_FIELD_NUMBER: _ClassVar[int]
    TERMINATED_FIELD_NUMBER: _ClassVar[int]
    TRUNCATED_FIELD_NUMBER: _ClassVar[int]
    INFOS_FIELD_NUMBER: _ClassVar[int]
    FINAL_OBSERVATIONS_FIELD_NUMBER: _ClassVar[int]
    FINAL_INFOS_FIELD_NUMBER: _ClassVar[int]
    observations: bytes
    rewards: bytes
    terminated: bytes
    truncated: bytes
    infos: bytes
    final_observations: bytes
    final_infos: bytes
    def __init__(self, observations: _Optional[bytes] = ..., rewards: _Optional[bytes] = ..., terminated: _Optional[bytes] = ..., truncated: _Optional[bytes] = ..., infos: _Optional[bytes] = ..., final_observations: _Optional[bytes] = ..., final_infos: _Optional[bytes] = ...) -> None: ...

class CloseSessionRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class CloseSessionResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class SessionRequest(_message.Message):
    __slots__ = ("create", "reset", "step", "close", "start_evaluation", "evaluation_step")
    CREATE_FIELD_NUMBER: _ClassVar[int]
    RESET_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    CLOSE_FIELD_NUMBER: _ClassVar[int]
    START_EVALUATION_FIELD_NUMBER: _ClassVar[int]
    EVALUATION_STEP_FIELD_NUMBER: _ClassVar[int]
    create: CreateSessionRequest
    reset: ResetRequest
    step: StepRequest
    close: CloseSessionRequest
    start_evaluation: StartEvaluationRequest
    evaluation_step: EvaluationStepRequest
    def __init__(self, create: _Optional[_Union[CreateSessionRequest, _Mapping]] = ..., reset: _Optional[_Union[ResetRequest, _Mapping]] = ..., step: _Optional[_Union[StepRequest, _Mapping]] = ..., close: _Optional[_Union[CloseSessionRequest, _Mapping]] = ..., start_evaluation: _Optional[_Union[StartEvaluationRequest, _Mapping]] = ..., evaluation_step: _Optional[_Union[EvaluationStepRequest, _Mapping]] = ...) -> None: ...

class Error(_message.Message):
    __slots__ = ("code", "message")
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    code: int
    message: str
    def __init__(self, code: _Optional[int] = ..., message: _Optional[str] = ...) -> None: ...

class SessionResponse(_message.Message):
    __slots__ = ("create", "reset", "step", "close", "error", "start_evaluation", "evaluation_step")
    CREATE_FIELD_NUMBER: _ClassVar[int]
    RESET_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    CLOSE_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    START_EVALUATION_FIELD_NUMBER: _ClassVar[int]
    EVALUATION_STEP_FIELD_NUMBER: _ClassVar[int]
    create: CreateSessionResponse
    reset: ResetResponse
    step: StepResponse
    close: CloseSessionResponse
    error: Error
    start_evaluation: StartEvaluationResponse
    evaluation_step: EvaluationStepResponse
    def __init__(self, create: _Optional[_Union[CreateSessionResponse, _Mapping]] = ..., reset: _Optional[_Union[ResetResponse, _Mapping]] = ..., step: _Optional[_Union[StepResponse, _Mapping]] = ..., close: _Optional[_Union[CloseSessionResponse, _Mapping]] = ..., error: _Optional[_Union[Error, _Mapping]] = ..., start_evaluation: _Optional[_Union[StartEvaluationResponse, _Mapping]] = ..., evaluation_step: _Optional[_Union[EvaluationStepResponse, _Mapping]] = ...) -> None: ...

class LinearPolicy(_message.Message):
    __slots__ = ("weights",)
    WEIGHTS_FIELD_NUMBER: _ClassVar[int]
    weights: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, weights: _Optional[_Iterable[float]] = ...) -> None: ...

class MlpLayer(_message.Message):
    __slots__ = ("weights", "bias")
    WEIGHTS_FIELD_NUMBER: _ClassVar[int]
    BIAS_FIELD_NUMBER: _ClassVar[int]
    weights: _containers.RepeatedScalarFieldContainer[float]
    bias: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, weights: _Optional[_Iterable[float]] = ..., bias: _Optional[_Iterable[float]] = ...) -> None: ...

class MlpPolicy(_message.Message):
    __slots__ = ("hidden", "activation", "layers")
    HIDDEN_FIELD_NUMBER: _ClassVar[int]
    ACTIVATION_FIELD_NUMBER: _ClassVar[int]
    LAYERS_FIELD_NUMBER: _ClassVar[int]
    hidden: _containers.RepeatedScalarFieldContainer[int]
    activation: Activation
    layers: _containers.RepeatedCompositeFieldContainer[MlpLayer]
    def __init__(self, hidden: _Optional[_Iterable[int]] = ..., activation: _Optional[_Union[Activation, str]] = ..., layers: _Optional[_Iterable[_Union[MlpLayer, _Mapping]]] = ...) -> None: ...

class Policy(_message.Message):
    __slots__ = ("linear", "mlp", "obs_mean", "obs_std", "output")
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    MLP_FIELD_NUMBER: _ClassVar[int]
    OBS_MEAN_FIELD_NUMBER: _ClassVar[int]
    OBS_STD_FIELD_NUMBER: _ClassVar[int]
    OUTPUT_FIELD_NUMBER: _ClassVar[int]
    linear: LinearPolicy
    mlp: MlpPolicy
    obs_mean: _containers.RepeatedScalarFieldContainer[float]
    obs_std: _containers.RepeatedScalarFieldContainer[float]
    output: PolicyOutput
    def __init__(self, linear: _Optional[_Union[LinearPolicy, _Mapping]] = ..., mlp: _Optional[_Union[MlpPolicy, _Mapping]] = ..., obs_mean: _Optional[_Iterable[float]] = ..., obs_std: _Optional[_Iterable[float]] = ..., output: _Optional[_Union[PolicyOutput, str]] = ...) -> None: ...

class RunEpisodesRequest(_message.Message):
    __slots__ = ("env_id", "config", "policy", "seeds", "record_infos")
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    ENV_ID_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    POLICY_FIELD_NUMBER: _ClassVar[int]
    SEEDS_FIELD_NUMBER: _ClassVar[int]
    RECORD_INFOS_FIELD_NUMBER: _ClassVar[int]
    env_id: str
    config: _containers.MessageMap[str, ConfigValue]
    policy: Policy
    seeds: _containers.RepeatedScalarFieldContainer[int]
    record_infos: bool
    def __init__(self, env_id: _Optional[str] = ..., config: _Optional[_Mapping[str, ConfigValue]] = ..., policy: _Optional[_Union[Policy, _Mapping]] = ..., seeds: _Optional[_Iterable[int]] = ..., record_infos: _Optional[bool] = ...) -> None: ...

class EpisodeResult(_message.Message):
    __slots__ = ("index", "seed", "episode_return", "steps", "fell", "mean_speed_error", "obs_count", "obs_sum", "obs_sum_sq", "obs_mean", "obs_m2", "infos")
    INDEX_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    EPISODE_RETURN_FIELD_NUMBER: _ClassVar[int]
    STEPS_FIELD_NUMBER: _ClassVar[int]
    FELL_FIELD_NUMBER: _ClassVar[int]
    MEAN_SPEED_ERROR_FIELD_NUMBER: _ClassVar[int]
    OBS_COUNT_FIELD_NUMBER: _ClassVar[int]
    OBS_SUM_FIELD_NUMBER: _ClassVar[int]
    OBS_SUM_SQ_FIELD_NUMBER: _ClassVar[int]
    OBS_MEAN_FIELD_NUMBER: _ClassVar[int]
    OBS_M2_FIELD_NUMBER: _ClassVar[int]
    INFOS_FIELD_NUMBER: _ClassVar[int]
    index: int
    seed: int
    episode_return: float
    steps: int
    fell: bool
    mean_speed_error: float
    obs_count: int
    obs_sum: _containers.RepeatedScalarFieldContainer[float]
    obs_sum_sq: _containers.RepeatedScalarFieldContainer[float]
    obs_mean: _containers.RepeatedScalarFieldContainer[float]
    obs_m2: _containers.RepeatedScalarFieldContainer[float]
    infos: bytes
    def __init__(self, index: _Optional[int] = ..., seed: _Optional[int] = ..., episode_return: _Optional[float] = ..., steps: _Optional[int] = ..., fell: _Optional[bool] = ..., mean_speed_error: _Optional[float] = ..., obs_count: _Optional[int] = ..., obs_sum: _Optional[_Iterable[float]] = ..., obs_sum_sq: _Optional[_Iterable[float]] = ..., obs_mean: _Optional[_Iterable[float]] = ..., obs_m2: _Optional[_Iterable[float]] = ..., infos: _Optional[bytes] = ...) -> None: ...

class SuiteInfo(_message.Message):
    __slots__ = ("id", "name", "version", "description", "env_id", "config", "episodes", "metrics", "speed_error_bar")
    class ConfigEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: ConfigValue
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[ConfigValue, _Mapping]] = ...) -> None: ...
    ID_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    VERSION_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    ENV_ID_FIELD_NUMBER: _ClassVar[int]
    CONFIG_FIELD_NUMBER: _ClassVar[int]
    EPISODES_FIELD_NUMBER: _ClassVar[int]
    METRICS_FIELD_NUMBER: _ClassVar[int]
    SPEED_ERROR_BAR_FIELD_NUMBER: _ClassVar[int]
    id: str
    name: str
    version: int
    description: str
    env_id: str
    config: _containers.MessageMap[str, ConfigValue]
    episodes: int
    metrics: _containers.RepeatedScalarFieldContainer[str]
    speed_error_bar: float
    def __init__(self, id: _Optional[str] = ..., name: _Optional[str] = ..., version: _Optional[int] = ..., description: _Optional[str] = ..., env_id: _Optional[str] = ..., config: _Optional[_Mapping[str, ConfigValue]] = ..., episodes: _Optional[int] = ..., metrics: _Optional[_Iterable[str]] = ..., speed_error_bar: _Optional[float] = ...) -> None: ...

class ListSuitesRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListSuitesResponse(_message.Message):
    __slots__ = ("suites",)
    SUITES_FIELD_NUMBER: _ClassVar[int]
    suites: _containers.RepeatedCompositeFieldContainer[SuiteInfo]
    def __init__(self, suites: _Optional[_Iterable[_Union[SuiteInfo, _Mapping]]] = ...) -> None: ...

class StartEvaluationRequest(_message.Message):
    __slots__ = ("suite", "client", "client_protocol_version")
    SUITE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    CLIENT_PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    suite: str
    client: str
    client_protocol_version: str
    def __init__(self, suite: _Optional[str] = ..., client: _Optional[str] = ..., client_protocol_version: _Optional[str] = ...) -> None: ...

class StartEvaluationResponse(_message.Message):
    __slots__ = ("evaluation_id", "suite", "spec", "observation", "protocol_version")
    EVALUATION_ID_FIELD_NUMBER: _ClassVar[int]
    SUITE_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    PROTOCOL_VERSION_FIELD_NUMBER: _ClassVar[int]
    evaluation_id: str
    suite: SuiteInfo
    spec: EnvSpec
    observation: bytes
    protocol_version: str
    def __init__(self, evaluation_id: _Optional[str] = ..., suite: _Optional[_Union[SuiteInfo, _Mapping]] = ..., spec: _Optional[_Union[EnvSpec, _Mapping]] = ..., observation: _Optional[bytes] = ..., protocol_version: _Optional[str] = ...) -> None: ...

class EvaluationStepRequest(_message.Message):
    __slots__ = ("evaluation_id", "action")
    EVALUATION_ID_FIELD_NUMBER: _ClassVar[int]
    ACTION_FIELD_NUMBER: _ClassVar[int]
    evaluation_id: str
    action: bytes
    def __init__(self, evaluation_id: _Optional[str] = ..., action: _Optional[bytes] = ...) -> None: ...

class EpisodeMetrics(_message.Message):
    __slots__ = ("index", "seed", "episode_return", "steps", "fell", "mean_speed_error", "distance", "mean_target_distance", "success")
    INDEX_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    EPISODE_RETURN_FIELD_NUMBER: _ClassVar[int]
    STEPS_FIELD_NUMBER: _ClassVar[int]
    FELL_FIELD_NUMBER: _ClassVar[int]
    MEAN_SPEED_ERROR_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_FIELD_NUMBER: _ClassVar[int]
    MEAN_TARGET_DISTANCE_FIELD_NUMBER: _ClassVar[int]
    SUCCESS_FIELD_NUMBER: _ClassVar[int]
    index: int
    seed: int
    episode_return: float
    steps: int
    fell: bool
    mean_speed_error: float
    distance: float
    mean_target_distance: float
    success: bool
    def __init__(self, index: _Optional[int] = ..., seed: _Optional[int] = ..., episode_return: _Optional[float] = ..., steps: _Optional[int] = ..., fell: _Optional[bool] = ..., mean_speed_error: _Optional[float] = ..., distance: _Optional[float] = ..., mean_target_distance: _Optional[float] = ..., success: _Optional[bool] = ...) -> None: ...

class EvaluationStepResponse(_message.Message):
    __slots__ = ("observation", "reward", "episode_index", "ended", "finished", "report_json")
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    REWARD_FIELD_NUMBER: _ClassVar[int]
    EPISODE_INDEX_FIELD_NUMBER: _ClassVar[int]
    ENDED_FIELD_NUMBER: _ClassVar[int]
    FINISHED_FIELD_NUMBER: _ClassVar[int]
    REPORT_JSON_FIELD_NUMBER: _ClassVar[int]
    observation: bytes
    reward: float
    episode_index: int
    ended: EpisodeMetrics
    finished: bool
    report_json: str
    def __init__(self, observation: _Optional[bytes] = ..., reward: _Optional[float] = ..., episode_index: _Optional[int] = ..., ended: _Optional[_Union[EpisodeMetrics, _Mapping]] = ..., finished: _Optional[bool] = ..., report_json: _Optional[str] = ...) -> None: ...

class RenderRequest(_message.Message):
    __slots__ = ("session_id", "env_indices", "width", "height")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    ENV_INDICES_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    env_indices: _containers.RepeatedScalarFieldContainer[int]
    width: int
    height: int
    def __init__(self, session_id: _Optional[str] = ..., env_indices: _Optional[_Iterable[int]] = ..., width: _Optional[int] = ..., height: _Optional[int] = ...) -> None: ...

class RenderedFrame(_message.Message):
    __slots__ = ("width", "height", "rgb")
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    RGB_FIELD_NUMBER: _ClassVar[int]
    width: int
    height: int
    rgb: bytes
    def __init__(self, width: _Optional[int] = ..., height: _Optional[int] = ..., rgb: _Optional[bytes] = ...) -> None: ...

class RenderResponse(_message.Message):
    __slots__ = ("frames",)
    FRAMES_FIELD_NUMBER: _ClassVar[int]
    frames: _containers.RepeatedCompositeFieldContainer[RenderedFrame]
    def __init__(self, frames: _Optional[_Iterable[_Union[RenderedFrame, _Mapping]]] = ...) -> None: ...
