"""Type stubs of the extension module ``dfl._native`` (see python/src/lib.rs)."""

from os import PathLike
from typing import Any, Optional, Union

class InputError(ValueError):
    """Bad input: the message names the field and value."""

class NumericalError(RuntimeError):
    """The input was accepted but the computation failed."""

class Run:
    @property
    def header(self) -> list[str]: ...
    @property
    def n_rows(self) -> int: ...
    @property
    def library_seconds(self) -> float: ...
    def rows_bytes(self) -> bytes: ...
    def summary_json(self) -> str: ...
    def summary_dict(self) -> dict[str, Any]: ...
    def csv_text(self) -> str: ...

class Case:
    @staticmethod
    def default() -> Case: ...
    @staticmethod
    def load(path: Union[str, PathLike[str]]) -> Case: ...
    @staticmethod
    def import_file(
        path: Union[str, PathLike[str]],
        dyr: Optional[Union[str, PathLike[str]]] = None,
        model: Optional[str] = None,
        frequency: Optional[float] = None,
        controller: Optional[Union[str, PathLike[str]]] = None,
        no_components: bool = False,
        no_q_limits: bool = False,
        default_dynamics: Optional[str] = None,
    ) -> tuple[Case, list[str], list[str]]: ...
    @staticmethod
    def from_toml(text: str) -> Case: ...
    def to_toml(self) -> str: ...
    @property
    def operating_points(self) -> list[str]: ...
    @property
    def machines(self) -> list[str]: ...
    def loadflow_json(self, op: str, plant: Optional[str] = None) -> str: ...
    def simulate(
        self,
        op: str,
        lam: Optional[float],
        t1: float,
        t2: Optional[float] = None,
        law: str = "none",
        plant: Optional[str] = None,
        t0: float = 0.1,
        line: Optional[str] = None,
        circuit: int = 1,
        t_end: Optional[float] = None,
        out_step: Optional[float] = None,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        fault_bus: Optional[str] = None,
        r_f: float = 0.0,
        x_f: float = 0.0,
        open: Optional[list[str]] = None,
        disturbance: Optional[str] = None,
        angle_ref: Optional[str] = None,
        method: str = "auto",
        network: str = "auto",
    ) -> Run: ...
    def cct_json(
        self,
        op: str,
        lam: Optional[float],
        tol: float = 1e-4,
        max: float = 3.0,
        t2: Optional[float] = None,
        law: str = "none",
        plant: Optional[str] = None,
        t0: float = 0.1,
        line: Optional[str] = None,
        circuit: int = 1,
        t_end: Optional[float] = None,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        fault_bus: Optional[str] = None,
        r_f: float = 0.0,
        x_f: float = 0.0,
        open: Optional[list[str]] = None,
        method: str = "auto",
        network: str = "auto",
    ) -> str: ...
    def lq_json(self, machine: int, q: Optional[list[float]] = None, r: float = 1.0) -> str: ...
    def eig_json(
        self,
        op: str,
        law: str = "none",
        plant: Optional[str] = None,
        stage: str = "post",
        line: Optional[str] = None,
        circuit: int = 1,
        reclosed: bool = False,
    ) -> str: ...
    def screen_json(
        self,
        op: str,
        laws: list[str],
        faults: str = "line-ends",
        branches: Optional[list[str]] = None,
        plant: Optional[str] = None,
        t0: float = 0.1,
        tol: float = 1e-3,
        max: float = 1.0,
        t_end: Optional[float] = None,
        r_f: float = 0.0,
        x_f: float = 0.0,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        method: str = "auto",
        threads: Optional[int] = None,
        top: Optional[int] = None,
        rank_t1: Optional[float] = None,
    ) -> str: ...
    def sweep(
        self,
        scenarios: list[
            tuple[str, str, Optional[float], float, Optional[float], Optional[str], Optional[str], Optional[list[str]]]
        ],
        threads: Optional[int] = None,
        t0: float = 0.1,
        line: Optional[str] = None,
        circuit: int = 1,
        t_end: Optional[float] = None,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        method: str = "auto",
        network: str = "auto",
    ) -> tuple[list[Optional[bool]], list[Optional[float]], list[Optional[str]]]: ...
