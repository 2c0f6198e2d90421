"""The states of a sweep and their selection: a pure function of the resolved config.

A state normally depends on nothing but the config. On the drying path (``drying.start =
"previous"``, docs/verification.md check 11.7) a dried state starts from the steady particles of the state
before it in the sweep (``StateCase.after``), so its result depends on that state's too: its
identity (:func:`state_digests`) chains the digest of the state before it onto its own.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache

from ..config import RunConfig, config_hash
from ..engine.targets import ResolvedState, resolve_state
from ..io.run_folder import same_nominal, state_folder_name


@dataclass(frozen=True)
class StateCase:
    """One state of the sweep: its place, its resolved state and its identity."""

    index: int
    nominal: float
    state: ResolvedState
    digest: str  # the config_hash of its result, checkpoint and failure files (:func:`state_digests`)
    after: int | None = None  # 'previous': the index of the state whose steady particles it starts from

    @property
    def turgor_target_pa(self) -> float:
        return self.state.turgor

    @property
    def start(self) -> str:
        """'fresh', 'estimate' or 'previous'."""
        return self.state.start

    @property
    def folder(self) -> str:
        return state_folder_name(self.index, self.nominal)

    @property
    def label(self) -> str:
        return f"state {self.index:02d} x={self.nominal:.2f}"


def expand_states(run_config: RunConfig) -> list[StateCase]:
    """The sweep's states in config order (state_index = position in [sweep].states), each resolved
    once per config (a copy of the cached list: callers may slice or reorder it)."""
    return list(_expand(run_config))


@lru_cache(maxsize=16)
def _expand(run_config: RunConfig) -> tuple[StateCase, ...]:
    """A state that starts on its own has :func:`cellshrink.config.config_hash` (the physics and its
    nominal X/X0) as its digest. A drying-path state starts from the state before it, so its digest
    also covers that state's: changing any earlier state of the chain (its nominal, its place)
    changes it."""
    p = run_config.params
    out: list[StateCase] = []
    for i, x in enumerate(run_config.states):
        state = resolve_state(p, x)
        after = i - 1 if state.start == "previous" and i > 0 else None
        digest = config_hash(run_config, x)
        if after is not None:
            digest = hashlib.sha256(f"{digest}:after:{out[after].digest}".encode("ascii")).hexdigest()
        out.append(StateCase(i, x, state, digest, after))
    return tuple(out)


def is_drying_path(run_config: RunConfig) -> bool:
    """Some states run as a chain: a dried state starts from the state before it (``drying.start =
    "previous"``, or ``"path_below_rest"`` with a state that buckles)."""
    return any(case.after is not None for case in expand_states(run_config))


def chain_problem(run_config: RunConfig) -> str | None:
    """Why the sweep cannot run as a drying path (one line), or None.

    With ``drying.start = "previous"`` the first state has nothing to start from unless it is the
    fresh state (which always starts from the fresh layout)."""
    first = expand_states(run_config)[0]
    if first.start == "previous":
        return (f"drying.start = '{run_config.params.drying.start}': the first state of sweep.states "
                f"({first.nominal:g}) has no state before it to start from; put the fresh state 1.0 first")
    return None


def state_digests(run_config: RunConfig) -> list[str]:
    """Each state's identity (the ``config_hash`` of its result, checkpoint and failure files; see
    :func:`_expand`)."""
    return [case.digest for case in _expand(run_config)]


def state_digest(run_config: RunConfig, index: int) -> str:
    return _expand(run_config)[index].digest


def select_indices(run_config: RunConfig, *, index: int | None = None,
                   nominals: list[float] | None = None) -> list[int]:
    """Indices to run: all, one (``index``), or those whose nominal is in ``nominals``.

    ValueError with a one-line message on an index out of range or a nominal not in the sweep.
    """
    n = len(run_config.states)
    if index is not None:
        if not 0 <= index < n:
            raise ValueError(f"--index {index}: out of range; allowed: 0..{n - 1}")
        chosen = [index]
    else:
        chosen = list(range(n))
    if nominals is not None:
        picked = []
        for x in nominals:
            match = [i for i, s in enumerate(run_config.states) if same_nominal(s, x)]
            if not match:
                raise ValueError(f"--states: {x:g} is not in the sweep; allowed: "
                                 + ", ".join(f"{s:g}" for s in run_config.states))
            picked.extend(i for i in match if i not in picked)
        chosen = [i for i in chosen if i in picked]
    return chosen


def slowest_first(run_config: RunConfig, indices: list[int]) -> list[int]:
    """``indices`` in the order a pool should start them: the states whose wall buckles (a
    compressed spherical estimate) first, in state order, then the spherical ones from the driest
    to the freshest. A buckled state takes several times the steps of a spherical one, and a drier
    sphere more than a fresher one (a smaller Δt over comparable windows), so the states left for
    the end of a sweep are the shortest ones (longest-first scheduling; docs/performance.md)."""
    cases = _expand(run_config)
    slow = [i for i in indices if cases[i].state.compressed]
    rest = sorted((i for i in indices if i not in slow), key=lambda i: run_config.states[i])
    return slow + rest
