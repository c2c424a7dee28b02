from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]
_Array = npt.NDArray[np.float64]
_Frame = Tuple[npt.ArrayLike, npt.ArrayLike]
_Frames = Union[Dict[str, _Frame], Sequence[_Frame]]

class Error(Exception):
    code: Optional[str]
    diagnostics: List["Diagnostic"]

class TaskError(Error): ...
class ModelError(Error): ...
class TrainError(Error): ...
class RunError(Error): ...
class DataError(Error, ValueError): ...

class Diagnostic:
    code: str
    severity: str
    file: str
    line: int
    column: int
    end_line: int
    end_column: int
    message: str
    help: Optional[str]

class Trajectory:
    array: _Array
    columns: List[str]
    states: npt.NDArray[np.int64]
    forward: _Array
    def __len__(self) -> int: ...

class Task:
    name: str
    dt: float
    columns: List[str]
    demonstrations: List[int]
    @classmethod
    def load(cls, path: _Path) -> "Task": ...
    def frames(self) -> List[Tuple[str, str, List[str]]]: ...
    def check(self) -> List[Diagnostic]: ...
    def compile(self) -> Dict[str, Any]: ...
    def train(self, alpha: Optional[float] = None, progress: bool = False) -> "Model": ...
    def eval(self, alphas: Sequence[float] = (0.0, 0.5, 1.0)) -> List[Dict[str, Any]]: ...
    def simulate(
        self,
        model: Optional["Model"] = None,
        initial_angle: Optional[float] = None,
        horizon: Optional[int] = None,
        solver: Optional[str] = None,
    ) -> "Simulation": ...

class Simulation:
    report: Dict[str, Any]
    scene: str
    success: bool
    criteria: List[Dict[str, Any]]
    trajectory: Trajectory
    joints: _Array
    joints_dt: float
    def failed(self) -> List[str]: ...

class Model:
    k: int
    dim: int
    alpha: float
    temporal: str
    frame_names: List[str]
    @classmethod
    def load(cls, path: _Path, task: Union[Task, _Path, None] = None) -> "Model": ...
    def save(self, path: _Path) -> None: ...
    def priors(self) -> _Array: ...
    def means(self, frame: Union[str, int] = 0) -> _Array: ...
    def covariances(self, frame: Union[str, int] = 0) -> _Array: ...
    def semi_tied(self, frame: Union[str, int] = 0) -> Optional[Tuple[_Array, _Array]]: ...
    def durations(self) -> Optional[_Array]: ...
    def initial(self) -> Optional[_Array]: ...
    def transitions(self) -> Optional[_Array]: ...
    def adapt(self, frames: _Frames) -> Tuple[_Array, _Array]: ...
    def score(self, demos: Optional[Sequence[int]] = None) -> float: ...
    def simulate(
        self,
        initial_angle: Optional[float] = None,
        horizon: Optional[int] = None,
        solver: Optional[str] = None,
    ) -> Simulation: ...
    def reproduce(
        self,
        frames: Optional[_Frames] = None,
        start: Optional[npt.ArrayLike] = None,
        horizon: Optional[int] = None,
        solver: Optional[str] = None,
        takeover: Optional[int] = None,
        demo: Optional[int] = None,
    ) -> Trajectory: ...

class TPSemiTiedHSMM:
    task_: Task
    model_: Model
    def __init__(
        self,
        k: int,
        alpha: float = 1.0,
        *,
        dt: float = 0.1,
        layout: Optional[Sequence[Tuple[str, Union[int, str]]]] = None,
        frames: Optional[Dict[str, str]] = None,
        derivatives: int = 1,
        init: Optional[str] = None,
        temporal: Optional[str] = None,
        topology: Optional[str] = None,
        cov_reg: Optional[float] = None,
        seed: Optional[int] = None,
        spread: Optional[float] = None,
        em: Optional[Dict[str, Any]] = None,
        semi_tied: Optional[Dict[str, Any]] = None,
        hsmm: Optional[Dict[str, Any]] = None,
        controller: Optional[Dict[str, Any]] = None,
    ) -> None: ...
    def fit(self, demos: Sequence[npt.ArrayLike], frames: Optional[Sequence[Dict[str, _Frame]]] = None) -> "TPSemiTiedHSMM": ...
    def score(self, demos: Sequence[npt.ArrayLike], frames: Optional[Sequence[Dict[str, _Frame]]] = None) -> float: ...
    def reproduce(
        self,
        frames: Optional[_Frames] = None,
        start: Optional[npt.ArrayLike] = None,
        horizon: Optional[int] = None,
        solver: Optional[str] = None,
    ) -> Trajectory: ...
