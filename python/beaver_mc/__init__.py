"""beaver-mc from Python: the Monte-Carlo turbulence engine around the nonlinear DHC-2
Beaver (FDC), with results handed over as Arrow without copies.

The functions call the Rust library directly (never the command line) and make the
same runs and datasets as the CLI, bit for bit:

>>> import beaver_mc as bm
>>> t = bm.trim(speed=45.0, altitude=609.6)          # CR4520
>>> t.residual < 1e-10
True
>>> run = bm.simulate(duration=2.0, integrator="rk4", step=0.01)
>>> run.status
'completed'
>>> import pyarrow as pa
>>> pa.table(run.timeseries).num_rows              # 50 Hz, both ends
101

A campaign (a TOML file, TOML text or a dict) runs into a dataset folder with
:func:`run`; :func:`open` reads one, its tables as Arrow streams of the committed
parts, and ``Dataset.analyze()`` judges it against theory. :func:`check_series` judges
records made elsewhere (numpy arrays, Arrow or polars tables). Errors are the
exceptions of :mod:`beaver_mc.errors`. The loaders of :mod:`beaver_mc.io`, the
independent theory of :mod:`beaver_mc.theory` and the figures of :mod:`beaver_mc.plot`
need pyarrow, polars and matplotlib (``pip install "./python[analysis]"``).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from . import _native
from . import errors
from ._progress import Bar
from .errors import (
    BeaverError,
    BeaverOSError,
    DatasetConflict,
    DatasetDamaged,
    DatasetExists,
    DatasetIncomplete,
    FormatError,
    SpecError,
    TrimError,
)

__version__: str = _native.__version__
#: Version of the numbers a run produces for a spec (a dataset's blocks carry it).
NUMERICS_VERSION: int = _native.NUMERICS_VERSION

__all__ = [
    "trim",
    "linearize",
    "bode",
    "simulate",
    "run",
    "open",
    "check_series",
    "campaign_info",
    "Trim",
    "Linearization",
    "Bode",
    "Run",
    "Dataset",
    "Analysis",
    "Verification",
    "SeriesCheck",
    "errors",
    "BeaverError",
    "SpecError",
    "TrimError",
    "DatasetDamaged",
    "DatasetIncomplete",
    "DatasetExists",
    "DatasetConflict",
    "FormatError",
    "BeaverOSError",
]


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return list(v)
    raise TypeError(f"{type(v).__name__} is not a setting value")


def _settings_json(settings: Mapping[str, Any], caller: str) -> str:
    """Keyword settings as JSON for the engine (which parses and checks them)."""
    for k, v in settings.items():
        if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
            err = SpecError(f"{caller}: {k}: expected a finite number, got {v}")
            err.key, err.file = k, caller
            raise err
    try:
        return json.dumps(dict(settings), default=_plain, allow_nan=False)
    except (TypeError, ValueError) as e:
        err = SpecError(f"{caller}: {e}")
        err.file = caller
        raise err from None


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


# --- trim, linearize, bode -------------------------------------------------------------


class Trim:
    """A trimmed flight condition: states and inputs by name, residual, iterations.

    ``to_dict()`` is the JSON of ``beaver-mc trim --json``.
    """

    def __init__(self, data: dict) -> None:
        self._data = data

    @property
    def states(self) -> dict[str, float]:
        """The 12 states in FDC order, by name (``V``, ``alpha``, … ``H``)."""
        return dict(zip(self._data["x_names"], self._data["x"]))

    @property
    def inputs(self) -> dict[str, float]:
        """The 12 inputs in FDC order, by name (``deltae`` … ``wwdot``)."""
        return dict(zip(self._data["u_names"], self._data["u"]))

    @property
    def residual(self) -> float:
        """Max-norm of the six force and moment equations at the solution."""
        return self._data["residual"]

    @property
    def iterations(self) -> int:
        return self._data["iterations"]

    @property
    def gamma(self) -> float:
        """Flight-path angle γ [rad]."""
        return self._data["gamma"]

    @property
    def warnings(self) -> list[str]:
        return list(self._data["warnings"])

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def to_dict(self) -> dict:
        """The trim as ``beaver-mc trim --json`` prints it."""
        return json.loads(json.dumps(self._data))

    def __repr__(self) -> str:
        d = self._data
        return f"Trim(V={d['v']} m/s, H={d['h']} m, alpha={d['alpha']:.6f} rad, residual={d['residual']:.1e})"


def trim(**settings: Any) -> Trim:
    """Trim the Beaver (``beaver-mc trim``): ``speed`` [m/s], ``altitude`` [m],
    ``gamma`` [rad] or ``pz`` [inHg], ``flaps`` [rad], ``rpm``, ``heading`` [rad],
    ``turn_rate`` [rad/s], ``zero_sideslip``.

    >>> import beaver_mc as bm
    >>> round(bm.trim(speed=45.0, altitude=1828.8).states["alpha_rad"], 4)  # CR4560
    0.1444
    """
    return Trim(json.loads(_native.trim(_settings_json(settings, "trim()"))))


class Linearization:
    """The linear model at a trim: ``A``, ``B``, ``C``, ``D`` (read-only numpy arrays,
    over the free states when states are fixed), their names, the modes."""

    def __init__(self, d: dict) -> None:
        self.trim = Trim(json.loads(d["trim"]))
        self.A: np.ndarray = _readonly(d["A"])
        self.B: np.ndarray = _readonly(d["B"])
        self.C: np.ndarray = _readonly(d["C"])
        self.D: np.ndarray = _readonly(d["D"])
        self.state_names: list[str] = d["state_names"]
        self.input_names: list[str] = d["input_names"]
        self.output_names: list[str] = d["output_names"]
        self.fixed: list[str] = d["fixed"]
        #: One dict per mode: name, eigenvalue [re, im], wn, zeta, period, …
        self.modes: list[dict] = json.loads(d["modes"])
        self.eigenvalues: np.ndarray = _readonly(
            np.array([complex(re, im) for re, im in d["eigenvalues"]])
        )

    def modes_table(self):
        """The modes as a pyarrow Table (one row per mode; ``pl.DataFrame`` takes it)."""
        import pyarrow as pa

        cols = ["name", "wn", "zeta", "period", "time_constant", "t_half", "t_double"]
        data = {c: [m[c] for m in self.modes] for c in cols}
        data["real"] = [m["eigenvalue"][0] for m in self.modes]
        data["imag"] = [m["eigenvalue"][1] for m in self.modes]
        return pa.table(data)

    def __repr__(self) -> str:
        return f"Linearization({len(self.state_names)} states, {len(self.modes)} modes)"


def linearize(fix: str | Iterable[str] | None = None, **settings: Any) -> Linearization:
    """Trim, then linearise there (``beaver-mc linearize``); ``fix`` removes states
    first (``"beta,p,r,phi,psi,ye"`` or a list).

    >>> import beaver_mc as bm
    >>> lin = bm.linearize()
    >>> lin.A.shape, lin.A.flags.writeable
    ((12, 12), False)
    """
    if fix is not None and not isinstance(fix, str):
        fix = ",".join(fix)
    return Linearization(_native.linearize(_settings_json(settings, "linearize()"), fix))


class Bode:
    """A frequency response: ``frequency_radps`` and, per output, ``magnitude_db`` and
    ``phase_deg`` (numpy arrays). ``to_dict()`` is ``beaver-mc bode --json``."""

    def __init__(self, d: dict) -> None:
        self.frequency_radps: np.ndarray = _readonly(d["frequency_radps"])
        self.outputs: dict[str, dict] = {
            k: {"unit": v["unit"], "magnitude_db": _readonly(v["magnitude_db"]),
                "phase_deg": _readonly(v["phase_deg"])}
            for k, v in d["outputs"].items()
        }
        self._json = d["json"]

    def to_dict(self) -> dict:
        return json.loads(self._json)

    def __repr__(self) -> str:
        return f"Bode({len(self.frequency_radps)} frequencies, outputs {list(self.outputs)})"


def bode(
    input: str,
    *,
    model: str = "lon",
    outputs: Iterable[str] | None = None,
    fix: str | Iterable[str] | None = None,
    from_radps: float = 0.01,
    to_radps: float = 100.0,
    points: int = 200,
    **settings: Any,
) -> Bode:
    """Frequency response of the linear model at the trim of ``settings`` from
    ``input`` (``elevator``, ``aileron``, … or a gust input ``wg``) to its states or
    ``outputs`` (``beaver-mc bode``)."""
    if fix is not None and not isinstance(fix, str):
        fix = ",".join(fix)
    return Bode(
        _native.bode(
            _settings_json(settings, "bode()"),
            input,
            model,
            list(outputs) if outputs is not None else None,
            fix,
            float(from_radps),
            float(to_radps),
            int(points),
        )
    )


# --- one run ----------------------------------------------------------------------------


class Run:
    """One run: ``status``, ``summary``, ``spec`` and ``timeseries``.

    ``timeseries`` is an Arrow table over the run's own buffers (``__arrow_c_stream__``):
    ``pa.table(run.timeseries)``, ``pl.DataFrame(run.timeseries)`` and DuckDB read it
    without a copy. ``write(path)`` writes the file ``beaver-mc simulate --out`` writes.
    """

    def __init__(self, native: Any) -> None:
        self._native = native

    @property
    def status(self) -> str:
        return self._native.status

    @property
    def message(self) -> str:
        return self._native.message

    @property
    def summary(self) -> dict:
        """status, message, t_end_s, the solver's statistics, rows."""
        return json.loads(self._native.summary_json())

    @property
    def spec(self) -> dict:
        """The run spec, as the single-run file's metadata holds it."""
        return json.loads(self._native.spec_json())

    @property
    def timeseries(self) -> Any:
        return self._native.timeseries()

    def write(self, path: str | os.PathLike) -> None:
        self._native.write(os.fspath(path))

    def __repr__(self) -> str:
        s = self.summary
        return f"Run(status={s['status']!r}, t_end_s={s['t_end_s']}, rows={s['rows']})"


def simulate(settings: Mapping[str, Any] | None = None, /, **kwargs: Any) -> Run:
    """One run (``beaver-mc simulate``), settings by the command's flag names with
    ``_`` for ``-`` (``duration``, ``integrator``, ``step``, ``turbulence``, ``noise_dt``,
    ``seed``, ``inputs=["elevator:block:amplitude=0.01,start=1,duration=1"]``, …), as a
    dict or as keywords. The same settings give the command's run bit for bit.

    Raises :class:`SpecError` for a bad setting and :class:`TrimError` when the
    operating point cannot be trimmed.
    """
    merged = dict(settings or {})
    merged.update(kwargs)
    return Run(_native.simulate(_settings_json(merged, "simulate()")))


# --- campaigns and datasets -------------------------------------------------------------


def _campaign_arg(campaign: Any) -> tuple[str, str]:
    if isinstance(campaign, Mapping):
        try:
            return "json", json.dumps(campaign, default=_plain, allow_nan=False)
        except (TypeError, ValueError) as e:
            err = SpecError(f"<campaign dict>: {e}")
            err.file = "<campaign dict>"
            raise err from None
    if isinstance(campaign, os.PathLike):
        return "path", os.fspath(campaign)
    if isinstance(campaign, str):
        if "\n" in campaign or "=" in campaign or "[" in campaign:
            return "toml", campaign
        return "path", campaign
    raise TypeError("campaign: a TOML path, TOML text or a dict")


def campaign_info(campaign: Any) -> dict:
    """Name, cells, runs, blocks and spec hash of a campaign, without running it."""
    return json.loads(_native.campaign_info(*_campaign_arg(campaign)))


def run(
    campaign: str | os.PathLike | Mapping[str, Any],
    out: str | os.PathLike,
    *,
    threads: int | None = None,
    shard: tuple[int, int] | None = None,
    resume: bool = False,
    progress: bool | Callable[[int, int, int], None] = True,
) -> "Dataset":
    """Run a campaign into the dataset folder ``out`` (``beaver-mc run``) and return
    the :class:`Dataset`; its ``summary`` says what this call did.

    ``campaign`` is a TOML file's path, TOML text or a dict of the same tables.
    ``threads`` (None: every core), ``shard=(i, n)`` runs blocks i, i+n, … only (the
    shards of several processes fill one dataset), ``resume`` continues a dataset.
    ``progress`` draws a bar on stderr, or calls ``progress(done, total, failed)``.

    The GIL is released while it runs. Ctrl-C (KeyboardInterrupt) stops at the next
    block boundary: the runs in progress finish, committed blocks stay, and the
    exception is raised; ``run(..., resume=True)`` then finishes the dataset, identical
    to an uninterrupted run.
    """
    kind, value = _campaign_arg(campaign)
    bar = None
    if progress is True:
        bar = Bar()
        callback: Callable | None = bar
    elif progress is False or progress is None:
        callback = None
    elif callable(progress):
        callback = progress
    else:
        raise TypeError("progress: True, False or a callable(done, total, failed)")
    try:
        summary = _native.run_campaign(
            kind, value, os.fspath(out), threads, tuple(shard) if shard else None,
            bool(resume), callback,
        )
    finally:
        if bar is not None:
            bar.close()
    ds = open(out)
    ds.summary = json.loads(summary)
    return ds


class Verification:
    """What ``Dataset.verify()`` found: ``intact``, committed and total blocks, and the
    problems by block (``block`` None: not of one block, e.g. a stray file)."""

    def __init__(self, d: dict) -> None:
        self.intact: bool = d["intact"]
        self.blocks_committed: int = d["blocks_committed"]
        self.blocks_total: int = d["blocks_total"]
        self.problems: list[dict] = d["problems"]

    def __bool__(self) -> bool:
        return self.intact

    def __repr__(self) -> str:
        return (f"Verification(intact={self.intact}, blocks {self.blocks_committed}/"
                f"{self.blocks_total}, {len(self.problems)} with problems)")


class Analysis:
    """What ``analyze`` found: ``passed``, the verdict tables as Arrow (``verdicts``,
    ``ensemble_psd``, ``departures``), ``to_dict()`` (``beaver-mc analyze --json``),
    ``report(dir)`` and ``write_stats(dir)``."""

    def __init__(self, native: Any) -> None:
        self._native = native

    @property
    def passed(self) -> bool:
        return self._native.passed

    @property
    def tables(self) -> dict[str, Any]:
        return self._native.tables()

    @property
    def verdicts(self) -> Any:
        """One row per cell × channel × statistic (stats/verdicts.parquet's rows)."""
        return self.tables["verdicts"]

    @property
    def ensemble_psd(self) -> Any:
        return self.tables["ensemble_psd"]

    @property
    def departures(self) -> Any:
        return self.tables["departures"]

    def to_dict(self) -> dict:
        return json.loads(self._native.json())

    def report(self, dir: str | os.PathLike) -> list[Path]:
        """Write the report (PNG, SVG, index.html) into ``dir``; the files written."""
        return [Path(p) for p in self._native.report(os.fspath(dir))]

    def write_stats(self, dir: str | os.PathLike) -> None:
        self._native.write_stats(os.fspath(dir))

    def __repr__(self) -> str:
        return f"Analysis(passed={self.passed})"


class Dataset:
    """A campaign dataset folder. ``runs``, ``psd``, ``timeseries`` and ``crossings`` are
    Arrow streams
    (``__arrow_c_stream__``) over the committed parts, each part checked against its
    block's marker before it is read; each access gives a new stream.
    ``stats`` holds the tables ``analyze`` wrote.
    """

    summary: dict | None = None

    def __init__(self, native: Any) -> None:
        self._native = native

    @property
    def dir(self) -> Path:
        return Path(self._native.dir)

    @property
    def manifest(self) -> dict:
        return json.loads(self._native.manifest_json())

    @property
    def n_blocks(self) -> int:
        return self._native.n_blocks

    @property
    def blocks_committed(self) -> int:
        return self._native.blocks_committed

    @property
    def complete(self) -> bool:
        return self.blocks_committed == self.n_blocks

    @property
    def runs(self) -> Any:
        return self._native.table("runs")

    @property
    def psd(self) -> Any:
        return self._native.table("psd")

    @property
    def timeseries(self) -> Any:
        return self._native.table("timeseries")

    @property
    def crossings(self) -> Any:
        """Up-crossing counts, maxima and moments per run × gust channel × level
        (format 2; empty in datasets of format 1)."""
        return self._native.table("crossings")

    @property
    def stats(self) -> dict[str, Any]:
        return self._native.stats()

    def verify(self) -> Verification:
        """Every committed part's size and SHA-256 against its marker (``verify``)."""
        return Verification(json.loads(self._native.verify_json()))

    def analyze(
        self, *, allow_partial: bool = False, gate_response: bool = False, verify: bool = True
    ) -> Analysis:
        """Judge the dataset against theory (``beaver-mc analyze``); a damaged dataset
        raises :class:`DatasetDamaged`, an incomplete one :class:`DatasetIncomplete`."""
        return Analysis(self._native.analyze(allow_partial, gate_response, verify))

    def __repr__(self) -> str:
        return f"Dataset({str(self.dir)!r}, blocks {self.blocks_committed}/{self.n_blocks})"


def open(dir: str | os.PathLike) -> Dataset:  # noqa: A001 - the library's name
    """Open the dataset folder ``dir``."""
    return Dataset(_native.open(os.fspath(dir)))


# --- records made elsewhere -------------------------------------------------------------


class SeriesCheck:
    """Records judged against sampled turbulence theory: ``passed``, ``results`` (one
    per series), ``to_dict()`` (``beaver-mc check-series --json``), ``report(dir)``."""

    def __init__(self, native: Any) -> None:
        self._native = native

    @property
    def passed(self) -> bool:
        return self._native.passed

    def to_dict(self) -> dict:
        return json.loads(self._native.json())

    @property
    def results(self) -> list[dict]:
        return self.to_dict()["results"]

    def report(self, dir: str | os.PathLike, title: str = "PSD vs theory") -> int:
        return self._native.report(os.fspath(dir), title)

    def __repr__(self) -> str:
        return f"SeriesCheck(passed={self.passed})"


def _records_arrays(records: Any) -> list[np.ndarray] | None:
    """numpy records as one contiguous float64 array per run (views of a C-contiguous
    float64 2-D array: no copy), or None for a table."""
    if isinstance(records, np.ndarray):
        if records.ndim != 2:
            err = SpecError(f"invalid records: a 2-D array (runs x samples), got {records.ndim}-D")
            err.key = "records"
            raise err
        a = np.ascontiguousarray(records, dtype=np.float64)
        return [a[i] for i in range(a.shape[0])]
    if isinstance(records, (list, tuple)):
        return [np.ascontiguousarray(r, dtype=np.float64) for r in records]
    return None


def check_series(
    records: Any,
    *,
    fs: float,
    component: str,
    speed: float,
    length: float,
    sigma: float,
    spectrum: str = "dryden",
    sampling: str = "exact",
    noise_dt: float | None = None,
    length_convention: str = "mil-f-8785c",
    nperseg: int | None = None,
    column: str | None = None,
    run_column: str = "run_index",
) -> SeriesCheck:
    """Judge turbulence records made elsewhere against sampled Dryden or von Kármán
    theory, as ``beaver-mc check-series`` does: the same verdicts and numbers.

    ``records`` is a 2-D numpy array (runs × samples; a C-contiguous float64 one is read
    in place), a list of 1-D arrays, or an Arrow or polars table in long form with a run
    column (``run_column``) and the series ``column``. ``component`` is ``u``, ``v`` or
    ``w``; ``sigma`` [m/s], ``length`` [m] (in ``length_convention``), ``speed`` [m/s],
    ``fs`` [Hz]; ``sampling="zoh"`` with ``noise_dt`` [s] for held white noise.
    """
    settings = {
        "fs": fs, "speed": speed, "spectrum": spectrum, "sampling": sampling,
        "noise_dt": noise_dt, "length_convention": length_convention,
        "nperseg": nperseg, "run_column": run_column,
    }
    text = _settings_json(settings, "check_series()")
    arrays = _records_arrays(records)
    if arrays is not None:
        spec = (column or component, component, float(sigma), float(length))
        runs = [str(i) for i in range(len(arrays))]
        return SeriesCheck(_native.check_arrays(arrays, runs, spec, text))
    if not hasattr(records, "__arrow_c_stream__") and not hasattr(records, "__arrow_c_array__"):
        raise TypeError("records: a 2-D numpy array, a list of arrays, or an Arrow/polars table")
    if column is None:
        err = SpecError("invalid column: a table's records need column= (the series' column)")
        err.key = "column"
        raise err
    spec = (column, component, float(sigma), float(length))
    return SeriesCheck(_native.check_table(records, [spec], text))
