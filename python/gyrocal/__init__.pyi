# Type stub of gyrocal's Python module (python/src/*.cpp): the names, arguments and units.
from typing import Any, Mapping, Optional, Sequence, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
PlanLike = Union[str, Mapping[str, Any]]

class Error(ValueError):
    """Bad input; str(e) is the program's message."""
    file: Optional[str]  # the file named, or None
    line: Optional[int]  # its line, or the 1-based row of an array, or None
    kind: str  # 'data' or 'usage'

class Log:
    """A gyro log in columns (t s; gx, gy, gz deg/s; wx, wy, wz deg/s; ax, ay, az m/s^2; temp deg C)."""
    def __init__(self, columns: Mapping[str, ArrayLike], source: str = "") -> None: ...
    @property
    def source(self) -> str: ...
    @property
    def format(self) -> str: ...
    @property
    def topic(self) -> str: ...
    @property
    def names(self) -> list[str]: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def notices(self) -> list[str]: ...
    def __len__(self) -> int: ...
    def __contains__(self, name: str) -> bool: ...
    def __getitem__(self, name: str) -> npt.NDArray[np.float64]: ...  # a view, no copy
    def __getattr__(self, name: str) -> npt.NDArray[np.float64]: ...  # log.gx: a view, no copy
    def gyro(self) -> npt.NDArray[np.float64]: ...  # (n, 3) deg/s, a new array
    def accel(self) -> npt.NDArray[np.float64]: ...  # (n, 3) m/s^2, a new array
    def save(self, path: str, comment: str = "") -> None: ...

def read_log(
    path: str,
    topic: Optional[str] = None,
    instance: Optional[int] = None,
    lsb_per_dps: float = 0.0,
    accel_lsb_per_g: float = 0.0,
    start_s: float = 0.0,
    end_s: float = ...,
    rate_hz: float = 0.0,
    columns: Sequence[str] = ...,
    threads: int = 0,
) -> Log: ...

class Means:
    """Plateau means, one row per plateau (gyrocal segment's means file)."""
    @property
    def table(self) -> np.ndarray: ...  # structured: axis, rate_dps, n, gx.., sd_gx.., wx.., t_start_s, t_end_s
    @property
    def warnings(self) -> list[str]: ...
    @property
    def method(self) -> str: ...
    def __len__(self) -> int: ...
    def save(self, path: str) -> None: ...

def read_means(path: str) -> Means: ...
def segment(
    log: Union[Log, str],
    plan: Optional[PlanLike] = None,
    settle_s: float = 2.0,
    min_hold_s: float = 10.0,
    min_samples: int = 20,
    full_scale_dps: float = 250.0,
    rate_tolerance_dps: float = 1e-3,
    accept_plan_mismatch: bool = False,
) -> Means: ...

class Model:
    """Raw gyro output (deg/s, sensor axes) to rate (deg/s, calibrated axes)."""
    @staticmethod
    def load(path: str) -> Model: ...
    @staticmethod
    def from_dict(doc: Mapping[str, Any]) -> Model: ...
    def save(self, path: str) -> None: ...
    def to_dict(self) -> dict[str, Any]: ...
    @property
    def type(self) -> str: ...
    @property
    def parameter_count(self) -> int: ...
    @property
    def summary(self) -> str: ...
    @property
    def thermal(self) -> bool: ...
    @property
    def source(self) -> str: ...
    @overload
    def compensate(self, log: Log) -> Log: ...
    @overload
    def compensate(
        self,
        raw: ArrayLike,  # (n, 3) deg/s; C-contiguous float64 is read in place
        *,
        temp: Optional[ArrayLike] = None,  # (n,) deg C, a thermal model
        t: Optional[ArrayLike] = None,  # (n,) s, a thermal part with a lag
        accel: Optional[ArrayLike] = None,  # (n, 3) m/s^2, a model removing the g-sensitivity
        out: Optional[npt.NDArray[np.float64]] = None,  # (n, 3), C-contiguous, not raw
        threads: int = 0,
    ) -> npt.NDArray[np.float64]: ...
    def export_c(
        self,
        *,
        numeric: str = "f32",  # f32, f64, q31
        prefix: str = "gyrocal",
        lsb_per_dps: float = 0.0,
        accel_lsb_per_g: float = 0.0,
        range_dps: float = 0.0,
        header_name: str = "",
        test_inputs: int = 20000,
        seed: int = 1,
    ) -> str: ...
    def export_px4(
        self,
        *,
        device: str = "",
        device_id: int = -1,
        lsb_per_dps: float = 0.0,
        accel_lsb_per_g: float = 0.0,
        range_dps: float = 0.0,
        max_dropped_percent: float = 5.0,
        max_dropped_dps: float = 0.0,
        allow_partial: bool = False,
    ) -> str: ...
    def export_ardupilot(
        self,
        *,
        device: str = "",
        device_id: int = -1,
        lsb_per_dps: float = 0.0,
        accel_lsb_per_g: float = 0.0,
        range_dps: float = 0.0,
        max_dropped_percent: float = 5.0,
        max_dropped_dps: float = 0.0,
        allow_partial: bool = False,
    ) -> str: ...

def fit(means: Union[Means, str], model: str = "linear", log: Optional[Log] = None, **settings: Any) -> Model: ...

def fit_thermal(
    log: Union[Log, str],  # a static thermal session with temp (deg C)
    degree: Union[int, str] = 3,  # 0 to 6, or "auto"
    hysteresis: str = "auto",  # auto, lag, off
    bin_c: float = 1.0,
    min_span_c: float = 10.0,
    weights: str = "temperature",  # or "time"
    base: Optional[Model] = None,
) -> Model: ...

class ProcedureFit:
    model: Model
    standard_errors: dict[str, Any]  # bias_dps, K, accel_bias_mps2, accel_K: 1 sigma
    warnings: list[str]
    report: str
    static_intervals: int
    motions_used: int
    gyro_direction_rms_deg: float

def fit_procedure(
    log: Log,
    procedure: str = "multi-position",  # or "ferraris"
    turn_deg: float = 360.0,
    gravity_mps2: float = 9.80665,
    g_sensitivity: bool = False,
    full_scale_dps: float = 250.0,
) -> ProcedureFit: ...

class Allan:
    """An Allan deviation curve, its intervals and the IEEE Std 952 noise terms."""
    @property
    def tau_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def adev(self) -> npt.NDArray[np.float64]: ...
    @property
    def adev_low(self) -> npt.NDArray[np.float64]: ...
    @property
    def adev_high(self) -> npt.NDArray[np.float64]: ...
    @property
    def edf(self) -> npt.NDArray[np.float64]: ...
    @property
    def noise_alpha(self) -> npt.NDArray[np.int32]: ...
    @property
    def kind(self) -> str: ...
    @property
    def unit(self) -> str: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def samples(self) -> int: ...
    @property
    def terms(self) -> dict[str, Any]: ...
    def to_dict(self) -> dict[str, Any]: ...

def allan(
    x: ArrayLike,  # one axis, deg/s (m/s^2 with accelerometer=True); float64 C-contiguous read in place
    rate_hz: float,
    taus: Union[str, int] = "octave",
    kind: str = "overlapping",  # plain, modified
    confidence: float = 0.683,
    accelerometer: bool = False,
    threads: int = 0,
) -> Allan: ...
def allan_log(
    path: str,
    taus: Union[str, int] = "octave",
    kind: str = "overlapping",
    confidence: float = 0.683,
    rate_hz: float = 0.0,
    gaps: str = "split",
    threads: int = 0,
) -> dict[str, Allan]: ...
def simulate(
    plan: Optional[PlanLike] = None,
    device: str = "paper",
    seed: int = 1,
    static_hours: float = 0.0,
) -> Log: ...
