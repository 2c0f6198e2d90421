"""The run folder: every file and folder name of a run, and the one object that answers what a
run folder holds (its states, the state of a nominal, a state's dumps, its resolved config).

::

    DIR/config.resolved.toml          the resolved config of the run (the folder's identity)
    DIR/metrics.csv                   one row per finished state (columns: cellshrink.io.columns)
    DIR/metrics.json                  companion of metrics.csv: the states in it, the missing ones and why
    DIR/montage.png                   `cellshrink render`: the states side by side
    DIR/metrics.png, history.png      default figures of `cellshrink plot` (and `plot --history`)
    DIR/cellshrink.sbatch, merge.sbatch, logs/   SLURM scripts and their logs
    DIR/states/NN_xX.XX/              one folder per state:
        result.json  failed.json  checkpoint.npz  state.log  history.csv
        final_particles.npz (drying.start = "previous": the steady particles the next state starts from)
        final.vtu  final.vtp  failure.vtu  failure.vtp  final.png (render)  history.png (plot --history)
        snap_00000500.vtu/.vtp ...  particles_vtu.pvd  particles_vtp.pvd

The bottom floor of the package (pathlib and tomllib only): io, plot, render, slurm, the sweep
and the commands all take their names and their answers from here. The resolved config is read
here as plain TOML and not resolved (config.py is a floor above): a caller that needs a
:class:`~cellshrink.config.RunConfig` resolves :meth:`RunFolder.config` itself, and pictures of a
folder made by an older cellshrink stay drawable when the parameter schema has grown.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

RESOLVED_CONFIG = "config.resolved.toml"
METRICS_CSV = "metrics.csv"
METRICS_JSON = "metrics.json"  # companion of metrics.csv: states merged, missing states and why
METRICS_PNG = "metrics.png"  # default figure of `cellshrink plot`
HISTORY_PNG = "history.png"  # default figure of `cellshrink plot --history`
MONTAGE_PNG = "montage.png"  # default montage of `cellshrink render`
STATES_DIR = "states"
ARRAY_SCRIPT = "cellshrink.sbatch"
MERGE_SCRIPT = "merge.sbatch"
SLURM_LOG_DIR = "logs"

RESULT_JSON = "result.json"
FAILED_JSON = "failed.json"
CHECKPOINT_NPZ = "checkpoint.npz"
STATE_LOG = "state.log"
HISTORY_CSV = "history.csv"  # the state's time series (every 20 steps), SI units in the header
# the drying path (drying.start = "previous"): the steady particles (x, v, m, rho at full precision)
# that the next state of the sweep starts from; written before result.json
FINAL_PARTICLES_NPZ = "final_particles.npz"
STATE_PNG = "final.png"  # `cellshrink render`: picture of final.vtu
OVITO_PNG = "final_ovito.png"  # `cellshrink render --ovito`: OVITO's picture of final.vtp
FINAL = "final"
FAILURE = "failure"
SNAP_PREFIX = "snap_"
DUMP_EXTENSIONS = ("vtu", "vtp")  # ParaView's UnstructuredGrid and OVITO's PolyData dumps
FINAL_VTU = f"{FINAL}.vtu"
FINAL_VTP = f"{FINAL}.vtp"

NOMINAL_TOLERANCE = 1e-9  # two nominal X/X0 closer than this are the same state
_STATE_DIR = re.compile(r"^\d+_x(\d+(?:\.\d+)?)$")


class RunFolderError(ValueError):
    """What a run folder cannot answer (no config, an unreadable one, a state not in the sweep):
    one line naming the folder or the file."""


def state_folder_name(index: int, nominal: float) -> str:
    """``NN_xX.XX``: the state's index and nominal moisture (2 decimals)."""
    return f"{index:02d}_x{nominal:.2f}"


def state_label(folder_name: str) -> str:
    """Label of a state folder: ``"05_x0.50"`` -> ``"X/X0 = 0.50"`` (other names unchanged)."""
    m = _STATE_DIR.match(folder_name)
    return f"X/X0 = {m.group(1)}" if m else folder_name


def same_nominal(a: float, b: float) -> bool:
    """The nominal moisture ``a`` names the state of nominal ``b`` (``--states`` matching)."""
    return abs(a - b) < NOMINAL_TOLERANCE


def pvd_name(ext: str) -> str:
    """The time-series collection of the dumps with extension ``ext``."""
    return f"particles_{ext}.pvd"


def snap_stem(step: int) -> str:
    return f"{SNAP_PREFIX}{step:08d}"


def snap_step(name: str) -> int | None:
    """The step of a snapshot file name (``snap_00000500.vtu`` → 500), None for other files."""
    stem = Path(name).stem
    digits = stem[len(SNAP_PREFIX):]
    return int(digits) if stem.startswith(SNAP_PREFIX) and digits.isdigit() else None


def temp_files(directory: Path) -> list[Path]:
    """Temp files of atomic writes (``.<name>.<random>.tmp``) in ``directory``."""
    return [p for p in Path(directory).glob(".*.tmp") if p.is_file()]


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


class StateFolder:
    """Paths of one state's folder."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def __eq__(self, other) -> bool:
        return isinstance(other, StateFolder) and self.path == other.path

    def __hash__(self) -> int:
        return hash(self.path)

    def __repr__(self) -> str:
        return f"StateFolder({str(self.path)!r})"

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def label(self) -> str:
        """``X/X0 = 0.50`` (:func:`state_label`)."""
        return state_label(self.name)

    @property
    def result(self) -> Path:
        return self.path / RESULT_JSON

    @property
    def failed(self) -> Path:
        return self.path / FAILED_JSON

    @property
    def checkpoint(self) -> Path:
        return self.path / CHECKPOINT_NPZ

    @property
    def final_particles(self) -> Path:
        return self.path / FINAL_PARTICLES_NPZ

    @property
    def log(self) -> Path:
        return self.path / STATE_LOG

    @property
    def history(self) -> Path:
        return self.path / HISTORY_CSV

    @property
    def picture(self) -> Path:
        return self.path / STATE_PNG

    @property
    def ovito_picture(self) -> Path:
        return self.path / OVITO_PNG

    @property
    def history_picture(self) -> Path:
        return self.path / HISTORY_PNG

    @property
    def final_vtu(self) -> Path:
        return self.dump(FINAL, "vtu")

    @property
    def final_vtp(self) -> Path:
        return self.dump(FINAL, "vtp")

    def dump(self, stem: str, ext: str) -> Path:
        return self.path / f"{stem}.{ext}"

    def dumps(self, stem: str) -> tuple[Path, ...]:
        """The dump files of ``stem`` (``final``, ``failure``, ``snap_…``), one per extension."""
        return tuple(self.dump(stem, ext) for ext in DUMP_EXTENSIONS)

    def pvd(self, ext: str) -> Path:
        return self.path / pvd_name(ext)

    def snapshots(self) -> list[Path]:
        return sorted(p for ext in DUMP_EXTENSIONS for p in self.path.glob(f"{SNAP_PREFIX}*.{ext}"))

    def has(self, name: str) -> bool:
        """The state folder holds the file ``name`` (e.g. ``final.vtu``, ``history.csv``)."""
        return (self.path / name).is_file()


@dataclass(frozen=True)
class StateEntry:
    """One state of a run folder: its place in ``[sweep] states``, its nominal X/X0, its folder."""

    index: int
    nominal: float
    folder: StateFolder

    @property
    def path(self) -> Path:
        return self.folder.path

    @property
    def label(self) -> str:
        return self.folder.label


class RunFolder:
    """One run folder: the paths of its files, and what it holds."""

    def __init__(self, root: Path | str):
        self.root = Path(root)

    # ------------------------------------------------------------------ the folder's own files
    @property
    def resolved_config(self) -> Path:
        return self.root / RESOLVED_CONFIG

    @property
    def metrics_csv(self) -> Path:
        return self.root / METRICS_CSV

    @property
    def metrics_json(self) -> Path:
        return self.root / METRICS_JSON

    @property
    def metrics_png(self) -> Path:
        return self.root / METRICS_PNG

    @property
    def history_png(self) -> Path:
        return self.root / HISTORY_PNG

    @property
    def montage_png(self) -> Path:
        return self.root / MONTAGE_PNG

    @property
    def states_dir(self) -> Path:
        return self.root / STATES_DIR

    @property
    def slurm_logs(self) -> Path:
        return self.root / SLURM_LOG_DIR

    @property
    def array_script(self) -> Path:
        return self.root / ARRAY_SCRIPT

    @property
    def merge_script(self) -> Path:
        return self.root / MERGE_SCRIPT

    def own_temp_files(self) -> list[Path]:
        """Temp files of killed writes of the run folder's own files."""
        names = (RESOLVED_CONFIG, METRICS_CSV, METRICS_JSON, ARRAY_SCRIPT, MERGE_SCRIPT)
        return [p for name in names for p in self.root.glob(f".{name}.*.tmp")]

    # ------------------------------------------------------------------ its resolved config
    def is_run_folder(self) -> bool:
        """The folder has a ``config.resolved.toml`` (readable or not)."""
        return self.resolved_config.is_file()

    def config_text(self) -> str:
        """The text of ``config.resolved.toml``; RunFolderError if there is none or it cannot be read."""
        path = self.resolved_config
        if not path.is_file():
            raise RunFolderError(f"{self.root}: no {RESOLVED_CONFIG}; is this a cellshrink run folder?")
        try:
            return path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise RunFolderError(f"{path}: unreadable ({_first_line(err)})") from None

    def config(self) -> dict:
        """``config.resolved.toml`` as plain TOML (not resolved); RunFolderError if it is missing,
        unreadable or not TOML."""
        text = self.config_text()
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise RunFolderError(f"{self.resolved_config}: unreadable ({_first_line(err)})") from None

    def nominals(self) -> list[float]:
        """The nominal X/X0 of ``[sweep] states``, in config order."""
        try:
            return [float(x) for x in self.config()["sweep"]["states"]]
        except (KeyError, TypeError, ValueError) as err:
            raise RunFolderError(f"{self.resolved_config}: not a readable run config (no sweep.states: "
                                 f"{_first_line(err)})") from None

    # ------------------------------------------------------------------ its states
    def state(self, index: int, nominal: float) -> StateFolder:
        return StateFolder(self.states_dir / state_folder_name(index, nominal))

    def states(self) -> list[StateEntry]:
        """Every state of the sweep (``[sweep] states`` of its config), in config order."""
        return [StateEntry(i, x, self.state(i, x)) for i, x in enumerate(self.nominals())]

    def states_for(self, nominal: float) -> list[StateEntry]:
        """The states of nominal X/X0 ``nominal``; RunFolderError if none is in the sweep."""
        states = self.states()
        match = [s for s in states if same_nominal(s.nominal, nominal)]
        if not match:
            raise RunFolderError(f"{nominal:g} is not in the sweep; allowed: "
                                 + ", ".join(f"{s.nominal:g}" for s in states))
        return match

    def state_for(self, nominal: float) -> StateEntry:
        """The (first) state of nominal X/X0 ``nominal``; RunFolderError if it is not in the sweep."""
        return self.states_for(nominal)[0]

    def select(self, nominals: list[float] | None, need: str,
               defaults: tuple[float, ...] | None = None) -> list[StateEntry]:
        """The states that hold the file ``need`` (e.g. ``final.vtu``).

        ``nominals``: exactly these (each must be in the sweep and have the file; RunFolderError
        naming the nominal); else those of ``defaults`` that have it, or if none do, every state
        that has it (RunFolderError when no state has it)."""
        if nominals is not None:
            picked: list[StateEntry] = []
            for x in nominals:
                match = self.states_for(x)
                if not match[0].folder.has(need):
                    raise RunFolderError(f"{x:g}: {self.root}/{STATES_DIR}/{match[0].folder.name} has no {need} "
                                         "(not finished?)")
                picked += [s for s in match if s not in picked]
            return picked
        have = [s for s in self.states() if s.folder.has(need)]
        picked = [s for s in have if defaults and any(same_nominal(s.nominal, x) for x in defaults)] or have
        if not picked:
            raise RunFolderError(f"{self.root}: no state has a {need} yet")
        return picked
