"""Typed stubs of the public API (docstrings in the modules)."""

from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Union
import os

import numpy as np
import numpy.typing as npt

from . import _pcsim
from ._errors import NumericalError as NumericalError
from ._errors import ScenarioError as ScenarioError
from ._errors import SessionError as SessionError
from ._pcsim import Observation as Observation
from ._pcsim import SessionState as SessionState
from ._result import RunResult as RunResult
from ._sweep import sweep as sweep

ScenarioLike = Union[None, str, os.PathLike[str], Mapping[str, Any]]
OverridesLike = Union[None, Mapping[str, Any], Sequence[str]]

__version__: str
RESULTS_COLUMNS: List[str]

class Session(_pcsim.Session):
    def __new__(
        cls, scenario: ScenarioLike = None, overrides: OverridesLike = None, *, trace: bool = True
    ) -> "Session": ...
    def __init__(
        self, scenario: ScenarioLike = None, overrides: OverridesLike = None, *, trace: bool = True
    ) -> None: ...
    def result(self, controller: str = "python") -> RunResult: ...
    def summary(self, controller: str = "python") -> Dict[str, Any]: ...
    def run(self, controller: Callable[[Observation], float]) -> RunResult: ...

def run(
    scenario: ScenarioLike = None,
    overrides: OverridesLike = None,
    *,
    controller: Optional[Callable[[Observation], float]] = None,
    trace: bool = True,
) -> RunResult: ...
def scenario(
    scenario: ScenarioLike = None, overrides: OverridesLike = None, *, commented: bool = True
) -> str: ...
def presets() -> Dict[str, Dict[str, Dict[str, Any]]]: ...
def presets_table() -> str: ...
