# Type stubs of the extension module built from crates/blurnav-py.

from collections.abc import Callable, Iterable, Mapping, Sequence
from os import PathLike
from typing import Any, Optional, Union, final

import numpy as np
import numpy.typing as npt
from typing_extensions import TypeAlias

_Path: TypeAlias = Union[str, PathLike[str]]
_Config: TypeAlias = Union[Mapping[str, Any], str, PathLike[str], None]
_Pose: TypeAlias = Union[Sequence[float], Mapping[str, Any]]
_Resolution: TypeAlias = Union[str, tuple[int, int], None]
_Events: TypeAlias = np.ndarray

__all__ = [
    "EVENT_DTYPE",
    "HDF5",
    "METHODS",
    "REPRODUCIBLE_COLUMNS",
    "TIMING_COLUMNS",
    "Checkpoint",
    "Command",
    "Emulator",
    "Perception",
    "Reader",
    "Renderer",
    "Scene",
    "Writer",
    "__version__",
    "aedat4_compressions",
    "as_events",
    "coc_px",
    "config_toml",
    "defaults",
    "design",
    "emulate_directory",
    "failed_record",
    "formats",
    "get_num_threads",
    "info",
    "job_name",
    "join_runs",
    "load_config",
    "open_checkpoint",
    "parse_args",
    "perceive",
    "read",
    "render",
    "rows_from_csv",
    "rows_to_csv",
    "run_jobs",
    "run_trial",
    "run_trials",
    "set_num_threads",
    "write",
    "write_benchmark_report",
    "write_report",
]

__version__: str
EVENT_DTYPE: np.dtype[np.void]
HDF5: bool
METHODS: list[str]
REPRODUCIBLE_COLUMNS: list[str]
TIMING_COLUMNS: list[str]

def as_events(events: npt.ArrayLike) -> _Events: ...
def set_num_threads(n: Optional[int]) -> None: ...
def get_num_threads() -> int: ...

# Recordings.
def read(
    path: _Path,
    format: Optional[str] = None,
    *,
    resolution: Optional[tuple[int, int]] = None,
    t_start_us: Optional[int] = None,
    t_end_us: Optional[int] = None,
) -> tuple[_Events, dict[str, Any]]: ...
def write(
    path: _Path,
    events: _Events,
    *,
    resolution: Optional[tuple[int, int]] = None,
    format: Optional[str] = None,
    compression: Optional[str] = None,
    camera: Optional[str] = None,
) -> None: ...
def info(
    path: _Path,
    format: Optional[str] = None,
    *,
    resolution: Optional[tuple[int, int]] = None,
    peak_bin_us: int = 1000,
) -> dict[str, Any]: ...
def formats() -> list[dict[str, Any]]: ...
def aedat4_compressions() -> list[str]: ...

@final
class Reader:
    def __new__(
        cls,
        path: _Path,
        format: Optional[str] = None,
        *,
        resolution: Optional[tuple[int, int]] = None,
        t_start_us: Optional[int] = None,
        t_end_us: Optional[int] = None,
        batch_events: Optional[int] = None,
        window_us: Optional[int] = None,
        window_origin: str = "clock",
    ) -> Reader: ...
    @property
    def metadata(self) -> dict[str, Any]: ...
    @property
    def path(self) -> str: ...
    @property
    def batch_events(self) -> int: ...
    @property
    def has_time_index(self) -> bool: ...
    @property
    def window_us(self) -> Optional[int]: ...
    @property
    def closed(self) -> bool: ...
    def seek(self, t_us: int) -> None: ...
    def next_batch(self) -> Optional[_Events]: ...
    def next_window(self) -> Optional[tuple[int, int, _Events]]: ...
    def read_all(self) -> _Events: ...
    # Fills `out` (a writable, contiguous 1-D EVENT_DTYPE array) in place
    # from the front; returns how many events were written.
    def read_into(self, out: _Events) -> int: ...
    def close(self) -> None: ...
    def __iter__(self) -> Reader: ...
    def __next__(self) -> _Events: ...
    def __enter__(self) -> Reader: ...
    def __exit__(self, *_args: object) -> bool: ...

@final
class Writer:
    def __new__(
        cls,
        path: _Path,
        *,
        resolution: Optional[tuple[int, int]] = None,
        format: Optional[str] = None,
        compression: Optional[str] = None,
        camera: Optional[str] = None,
    ) -> Writer: ...
    def write(self, events: _Events) -> None: ...
    def close(self) -> None: ...
    @property
    def format(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def events_written(self) -> int: ...
    @property
    def closed(self) -> bool: ...
    def __enter__(self) -> Writer: ...
    def __exit__(self, *_args: object) -> bool: ...

# Emulation.
@final
class Emulator:
    def __new__(
        cls,
        width: int,
        height: int,
        *,
        seed: int = 1,
        config: Optional[Mapping[str, Any]] = None,
        signal_only: bool = False,
        **settings: Any,
    ) -> Emulator: ...
    def emulate(self, frame: npt.NDArray[np.floating[Any]], t_us: int) -> _Events: ...
    def reset(self, frame: npt.NDArray[np.floating[Any]], t_us: int) -> None: ...
    def emulate_frames(
        self, frames: npt.NDArray[np.float32], timestamps_us: npt.NDArray[np.int64]
    ) -> _Events: ...
    @property
    def counts(self) -> dict[str, int]: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def last_time_us(self) -> Optional[int]: ...
    @property
    def config(self) -> dict[str, Any]: ...
    def contrast_thresholds(self, x: int, y: int) -> tuple[float, float]: ...

def emulate_directory(
    directory: _Path,
    *,
    fps: Optional[float] = None,
    timestamps_file: Optional[_Path] = None,
    srgb: bool = False,
    seed: int = 1,
    config: Optional[Mapping[str, Any]] = None,
    signal_only: bool = False,
    **settings: Any,
) -> tuple[_Events, dict[str, Any]]: ...

# Scenes and rendering.
@final
class Scene:
    @staticmethod
    def generate(
        seed: int = 1,
        *,
        density: Optional[float] = None,
        params: Optional[Mapping[str, Any]] = None,
        **settings: Any,
    ) -> Scene: ...
    @staticmethod
    def empty_room(
        seed: int = 1, *, params: Optional[Mapping[str, Any]] = None, **settings: Any
    ) -> Scene: ...
    @staticmethod
    def load(path: _Path) -> Scene: ...
    @staticmethod
    def from_toml(text: str) -> Scene: ...
    @staticmethod
    def from_dict(value: Mapping[str, Any]) -> Scene: ...
    def save(self, path: _Path) -> None: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    @property
    def trunks(self) -> npt.NDArray[np.float64]: ...
    @property
    def room(self) -> tuple[list[float], list[float], Optional[float]]: ...
    def collision(
        self, point: Sequence[float], radius_m: float
    ) -> Optional[tuple[str, Optional[int]]]: ...
    def clearance(self, point: Sequence[float]) -> tuple[float, tuple[str, Optional[int]]]: ...
    def floor_height_m(self, x: float, y: float) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Renderer:
    def __new__(
        cls,
        *,
        lens: Optional[Mapping[str, Any]] = None,
        config: Optional[Mapping[str, Any]] = None,
        mode: Optional[str] = None,
    ) -> Renderer: ...
    def render(
        self, scene: Scene, pose: _Pose
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def render_depth(self, scene: Scene, pose: _Pose) -> npt.NDArray[np.float32]: ...
    def coc_map_px(self) -> npt.NDArray[np.float32]: ...
    @property
    def mode(self) -> str: ...
    @mode.setter
    def mode(self, mode: str) -> None: ...
    def set_f_number(self, f_number: float) -> None: ...
    def set_focus_distance_m(self, focus_distance_m: float) -> None: ...
    @property
    def lens(self) -> dict[str, Any]: ...
    @property
    def config(self) -> dict[str, Any]: ...

def render(
    scene: Scene,
    pose: _Pose,
    mode: Optional[str] = None,
    *,
    lens: Optional[Mapping[str, Any]] = None,
    config: Optional[Mapping[str, Any]] = None,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
def defaults(section: str) -> dict[str, Any]: ...
def coc_px(depth_m: float, *, lens: Optional[Mapping[str, Any]] = None) -> float: ...

# Perception.
@final
class Command:
    @property
    def t_us(self) -> int: ...
    @property
    def target_px(self) -> Optional[tuple[float, float]]: ...
    @property
    def target_yaw_rad(self) -> float: ...
    @property
    def target_pitch_rad(self) -> float: ...
    @property
    def velocity_body_mps(self) -> tuple[float, float, float]: ...
    @property
    def blocked(self) -> bool: ...
    @property
    def events_in_window(self) -> int: ...
    def to_dict(self) -> dict[str, Any]: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Perception:
    def __new__(
        cls,
        config: _Config = None,
        *,
        sensor: Optional[Mapping[str, Any]] = None,
        lens: Optional[Mapping[str, Any]] = None,
        goal_bearing: tuple[float, float] = ...,
    ) -> Perception: ...
    def push(self, events: _Events) -> list[Command]: ...
    def advance_to(self, t_us: int) -> list[Command]: ...
    def flush(self) -> list[Command]: ...
    def process_window(self, events: _Events, t_start_us: int, t_end_us: int) -> Command: ...
    def sharpness(self) -> npt.NDArray[np.float32]: ...
    @property
    def sharpness_grid(self) -> dict[str, int]: ...
    def event_frame(self) -> npt.NDArray[np.uint16]: ...
    def obstacle_mask(self) -> npt.NDArray[np.uint8]: ...
    def set_goal_bearing(self, yaw_rad: float, pitch_rad: float) -> None: ...
    def reset(self) -> None: ...
    @property
    def stats(self) -> dict[str, int]: ...
    @property
    def last_step(self) -> dict[str, float]: ...
    @property
    def window_us(self) -> int: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def sensor(self) -> dict[str, Any]: ...

def perceive(
    path: _Path,
    config: _Config = None,
    *,
    format: Optional[str] = None,
    goal_yaw_deg: float = 0.0,
    goal_pitch_deg: float = 0.0,
    drop_invalid: bool = False,
) -> tuple[list[Command], dict[str, Any]]: ...

# Evaluation.
def run_trials(
    config: _Config = None,
    trials: Optional[Iterable[Any]] = None,
    methods: Union[str, Sequence[str], None] = None,
    *,
    densities: Union[str, Sequence[str], None] = None,
    trial_set: Optional[Mapping[str, Any]] = None,
    resolution: _Resolution = None,
    num_threads: Optional[int] = None,
    progress: Optional[Callable[[], object]] = None,
    full: bool = False,
) -> Any: ...
def run_trial(
    config: _Config = None,
    trial: int = 0,
    method: str = "defocus",
    *,
    density: str = "medium",
    trial_set: Optional[Mapping[str, Any]] = None,
    resolution: _Resolution = None,
    num_threads: Optional[int] = None,
) -> dict[str, Any]: ...
def join_runs(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]: ...
def write_benchmark_report(
    out_dir: _Path,
    run: Mapping[str, Any],
    config: _Config = None,
    *,
    methods: Union[str, Sequence[str], None] = None,
    densities: Union[str, Sequence[str], None] = None,
    trial_set: Optional[Mapping[str, Any]] = None,
    resolution: _Resolution = None,
    threads: Optional[int] = None,
) -> str: ...
def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str: ...
def rows_from_csv(text: str) -> list[dict[str, Any]]: ...
def load_config(config: _Config = None, *, resolution: _Resolution = None) -> dict[str, Any]: ...
def config_toml(config: _Config = None, *, resolution: _Resolution = None) -> str: ...

# Optics design (blurnav-design).
def design(
    spec: Union[Mapping[str, Any], str, PathLike[str], None] = None,
    *,
    out: Optional[_Path] = None,
) -> dict[str, Any]: ...

# The distributed driver (blurnav.distributed): plans as JSON text, jobs as
# dicts, records as JSON lines.
def parse_args(kind: str, argv: list[str]) -> dict[str, Any]: ...

@final
class Checkpoint:
    def append(self, line: str) -> None: ...
    @property
    def path(self) -> PathLike[str]: ...

def open_checkpoint(
    kind: str, plan: str, out_dir: _Path, resume: bool
) -> tuple[Checkpoint, list[dict[str, Any]], int]: ...
def run_jobs(
    kind: str, plan: str, jobs: Sequence[Mapping[str, Any]], threads: int
) -> list[str]: ...
def failed_record(kind: str, plan: str, job: Mapping[str, Any], error: str) -> str: ...
def job_name(kind: str, job: Mapping[str, Any]) -> str: ...
def write_report(
    kind: str, plan: str, out_dir: _Path, threads: Optional[int] = None, wall_s: float = 0.0
) -> dict[str, Any]: ...
