"""Wall-only buckling benchmark (docs/verification.md, check 11.6): the bare wall (no fluid) deflated
under volume control; its critical pressure against the classical thin-shell value.

Model: the engine's wall kernels, unchanged -- neo-Hookean bonds (eq. W1), the implicit bond dashpot
(W3), discrete-shell bending (B1–B5; κ = G T0³/3, rest angles of the stress-free wall) and
self-contact (SC1 through the engine's neighbour list and pair loop with n_fluid = 0, strength SC2
at P_T0) -- plus a uniform external pressure p and a mass-proportional velocity damping.

Pressure load. A uniform pressure p outside a closed, outward-oriented triangle mesh has the
potential p·V, V = Σ_t x_a·(x_b × x_c)/6. Its nodal force is F_i = −p ∂V/∂x_i, and

    ∂V/∂x_i = Σ_{t ∋ i} N_t/6,   N_t = (x_b − x_a) × (x_c − x_a) = 2 A_t n̂_t,

i.e. each triangle carries p A_t n̂_t, one third to each vertex (:func:`volume_gradient`): the exact
gradient Σ_{(i,b,c) ∋ i} (x_b × x_c)/6 differs from it by x_i × Σ_fan (x_b − x_c)/6 = 0 on a closed fan.

Volume control. p = K_c (V − V*(t))/V_rest: a stiff volumetric spring (K_c = control_stiffness ×
4 G T0/R_r, the wall's own V dP/dV at rest) of energy ½ K_c (V − V*)²/V_rest, whose force is exactly
−p ∂V/∂x. The snap to the dimpled branch then happens at nearly fixed volume: the run stays bounded.

Network moduli (:func:`network_moduli`). Under a uniform in-plane strain ε a bond stores
½ k_b l0² (ê·ε·ê)², k_b = 12 G T0 A_b/l0² (W1): energy density ½ ε:C:ε, C = (12 G T0/A) Σ_b A_b ê⊗ê⊗ê⊗ê.
The orientation average of ê⊗ê⊗ê⊗ê is (δδ + δδ + δδ)/8 for every unit ê, so the isotropic part of C
has λ = μ = (3/2) G T0 whatever the triangle shapes (exactly isotropic on an equilateral lattice):

    Y = 4μ(λ + μ)/(λ + 2μ) = 4 G T0,   ν = λ/(λ + 2μ) = 1/3,   K = λ + μ = Y/(2(1 − ν)) = 3 G T0.

Uniform dilation measures K only: a membrane sphere has dP/dλ = 2Y/((1 − ν)R) = 4K/R, the wall law
P(λ) = (2 G T0/R_r)(λ − λ⁻⁵) has dP/dλ(1) = 12 G T0/R_r, the same. The icosphere's triangles are
not equilateral: per triangle, Y over the stress directions spans 2.8–4.6 G T0 (level 4).

Classical buckling (:func:`classical_buckling_pressure`, :func:`buckling_wavelength`). A wrinkle
w ∝ cos(q·x) of a shallow spherical shell under p has stiffness κq⁴ + Y/R² − pRq²/2, which first
vanishes at q_c⁴ = Y/(κR²):  p_c = 4√(κY)/R_r²,  ℓ_b = 2π/q_c = 2π (κ R_r²/Y)^¼.
With κ/Y = T0²/12: p_c = (4/√3) G T0²/R_r² and ℓ_b = 2π (R_r T0)^½/12^¼; the spec's form
2π (R_r T0)^½/(12 (1 − ν²))^¼ with ν = 1/3 is 3 % longer (the shorter one must span 6 rest bonds).
Measured at the defaults: p_max = 0.715 p_c (half the rate: −1.5 %); the dimples nucleate at the
icosphere's five-fold vertices, the dominant imperfection below ~1e-2 bond (see the benchmark report).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import theory
from ..theory import classical_buckling_pressure
from ..geometry import (bond_incidence, bond_rest_areas, hinge_incidence, icosphere, icosphere_bond_length_stats,
                        mesh_edges, mesh_hinges)
from ..engine.bare_wall import BareState as _State, BareWall as _Wall, half_kick as _half_kick
from ..engine.bare_wall import wall_forces as _forces, wall_time_step as _time_step
from ..params import ModelParams
from ..physics.ambient import volume_gradient
from ..physics.bending import hinge_angles, hinge_rest_state
from ..physics.integrate import drift
from ..physics.intersection import wall_self_intersections
from ..physics.self_contact import self_contact_strength, wall_exclusion_csr

BENCHMARK_THICKNESS = 0.8e-6  # m: ℓ_b = 6.3 rest bonds at level 4 and R_r = 40.7 µm
RAMP_PERIODS = 2.0  # the deflation rate relaxes to each new value over RAMP_PERIODS breathing periods
FAST = 8.0  # rate factor before p reaches slow_from·p_c and after the snap (linear, rate-insensitive parts)


def network_moduli(shear_modulus: float, thickness: float) -> tuple[float, float, float, float]:
    """(Y, ν, K, μ) = (4 G T0, 1/3, 3 G T0, 3/2 G T0) of the W1 network, orientation-averaged."""
    gt = shear_modulus * thickness
    return 4.0 * gt, 1.0 / 3.0, 3.0 * gt, 1.5 * gt


def buckling_wavelength(kappa: float, young_2d: float, radius: float) -> float:
    """ℓ_b = 2π (κR²/Y)^¼, the wavelength of the critical mode q_c⁴ = Y/(κR²)."""
    return 2.0 * math.pi * (kappa * radius**2 / young_2d) ** 0.25


def benchmark_params() -> ModelParams:
    """The apple wall with the benchmark thickness T0 = 0.8 µm at icosphere level 4."""
    return ModelParams.for_food("apple", cell={"wall_thickness_m": BENCHMARK_THICKNESS},
                                resolution={"wall_subdivisions": 4})


def benchmark_rest_radius() -> float:
    """R_r = 40.72 µm of the published apple wall (wall law at T0 = 126 nm), kept for the thick wall."""
    return ModelParams.for_food("apple").derived.rest_radius


def pressure_nodal_forces(x, triangles, pressure: float) -> tuple[np.ndarray, float]:
    """Nodal forces F_i = −p ∂V/∂x_i of a uniform external ``pressure`` p (> 0 pushes inward) on
    the closed wall mesh ``x`` (V,3), ``triangles`` (F,3), as the driver applies them; returns (F, V)."""
    xx = np.ascontiguousarray(x, dtype=np.float64)
    grad = np.empty_like(xx)
    vol = volume_gradient(xx, 0, np.ascontiguousarray(triangles, dtype=np.int64), grad)
    return -pressure * grad, vol


def _make_wall(params: ModelParams, rest_radius: float, imperfection: float, kind: str, seed: int,
               self_contact: bool) -> tuple[_Wall, _State]:
    """The wall and its start. Vertices of the icosphere at R_r moved radially by imperfection × mean
    rest bond × N(0, 1); the rest geometry (l0, A_b, θ̄, k_e, as engine.layout builds it) is taken from
    that wall ("shape") or from the perfect sphere ("position"); SC1 law (d_c, k) of eq. SC2."""
    if kind not in ("shape", "position"):
        raise ValueError(f"imperfection_kind must be 'shape' or 'position', got {kind!r}")
    c, level = params.cell, params.resolution.wall_subdivisions
    unit, tris = icosphere(level)
    noise = np.random.default_rng(seed).standard_normal(unit.shape[0])
    moved = np.ascontiguousarray(unit * (rest_radius * (1.0 + imperfection * icosphere_bond_length_stats(level)[2]
                                                        * noise))[:, None])
    rest, n, edges, hinges = moved if kind == "shape" else unit * rest_radius, unit.shape[0], mesh_edges(tris), \
        mesh_hinges(tris)
    l0 = np.linalg.norm(rest[edges[:, 1]] - rest[edges[:, 0]], axis=1)
    area0 = bond_rest_areas(rest, tris, edges)
    kappa = 0.0 if not params.wall.bending else (params.wall.bending_rigidity_j or theory.shell_bending_rigidity(
        c.wall_shear_modulus_pa, c.wall_thickness_m))
    contact = (0.0, 0.0)
    if self_contact:
        d_c = params.wall.self_contact_range * float(l0.mean())
        contact = (d_c, self_contact_strength(c.turgor_fresh_pa, float(area0.sum()) / n, d_c,
                                              params.wall.self_contact_gap))
    w = _Wall(tris, edges, bond_incidence(n, edges), l0, area0, hinges,
              (*hinge_rest_state(rest, hinges, kappa), *hinge_incidence(n, hinges)), wall_exclusion_csr(n, edges),
              contact, params.derived.wall_mass_total / n, c.wall_shear_modulus_pa * c.wall_thickness_m,
              params.derived.wall_damping, kappa, rest_radius, volume_gradient(rest, 0, tris, np.empty_like(rest)),
              float(area0.sum()))
    return w, _State(moved, w.mass, hinges.shape[0])


@dataclass
class BucklingResult:
    """Outcome of :func:`run_buckling`.

    Path (a row every ``record_every`` steps): ``time`` (s), ``volume`` V/V_rest, ``pressure`` p (Pa,
    external). ``p_max``: the largest p of any step, at ``volume_at_p_max``; ``p_c`` = 4√(κY)/R_r²;
    ``ratio`` = p_max/p_c; ``wavelength_bonds``: ℓ_b = 2π(κR_r²/Y)^¼ / mean rest bond
    (``wavelength_bonds_spec``: the spec's form, ν = 1/3). Uniform compression before the snap:
    ``law_ratio`` the median p/(−P(λ)) in the slow part (p < 0.8 p_max), wall law P(λ) = (2 G T0/R)
    (λ − λ⁻⁵), λ = (V/V_rest)^⅓, R = 3V_rest/A_rest; ``slope`` the −dp/dλ fitted in the fast part
    (0.1 p_max < p < p_slow, a steady lag), in G T0/R_r (12 at λ → 1: 4K, K = 3 G T0).
    ``positions`` (V,3) the final wall, ``self_intersections`` its crossing triangle pairs, ``dimples``
    its inverted regions (:func:`count_dimples`) of ``dimple_sizes`` vertices.
    """

    time: np.ndarray
    volume: np.ndarray
    pressure: np.ndarray
    p_max: float
    volume_at_p_max: float
    p_c: float
    ratio: float
    wavelength_bonds: float
    wavelength_bonds_spec: float
    law_ratio: float
    slope: float
    buckled: bool
    steps: int
    wall_time: float
    positions: np.ndarray
    triangles: np.ndarray
    self_intersections: int
    dimples: int
    dimple_sizes: list = field(default_factory=list)
    info: dict = field(default_factory=dict)


def run_buckling(params: ModelParams | None = None, *, rest_radius: float | None = None, rate: float = 2.5e-4,
                 imperfection: float = 3e-3, imperfection_kind: str = "shape", seed: int = 0,
                 damping_ratio: float = 0.1, slow_from: float = 0.4, control_stiffness: float = 10.0,
                 drop: float = 0.25, post_strain: float = 0.02, hold_periods: float = 5.0, max_strain: float = 0.1,
                 self_contact: bool = True, cfl: float = 0.3, record_every: int = 10,
                 max_steps: int | None = None) -> BucklingResult:
    """Deflate the bare wall under volume control through its buckling snap (§11.6).

    ``params``: G, T0, κ (wall.bending, bending_rigidity_j), wall mass, γ, self-contact settings, wall
    level; default :func:`benchmark_params`. ``rest_radius`` R_r: default ``params.derived.rest_radius``
    (the wall law), or :func:`benchmark_rest_radius` when ``params`` is None. Imperfection: each vertex
    moved radially by ``imperfection`` × mean rest bond × N(0, 1) (``seed``); ``imperfection_kind``
    "shape" makes that the stress-free rest shape (l0, A_b, θ̄, k_e from it: a geometric imperfection;
    the wall starts at rest on it), "position" keeps the perfect sphere as the rest shape and only
    starts from the moved vertices (like the engine's layout, §11.7; that relaxes away before the snap).
    The target volume V* falls by ``rate`` × V_rest per breathing period T_b = 2π/ω_b,
    ω_b² = 12 G T0/(ρ_s R_r²) (ρ_s the wall mass per area), FAST × faster until p reaches ``slow_from``
    × p_c and after the snap (each change relaxed over 2 T_b, from 0 at the start). Mass-proportional
    damping c = 2 ζ ω_b (ζ = ``damping_ratio``) on top of the bond dashpot (W3). Buckled: p < (1 −
    ``drop``) p_max, p_max > 0.1 p_c; then ``post_strain`` more, held for ``hold_periods`` T_b. Also
    stops at ``max_strain`` or ``max_steps``. Kick–drift–kick with Δt = cfl √(m_w/k_max); the dashpot
    and the damping act exactly per half kick.
    """
    if params is None:
        params, rest_radius = benchmark_params(), rest_radius or benchmark_rest_radius()
    rest_radius, g, t0 = float(rest_radius or params.derived.rest_radius), params.cell.wall_shear_modulus_pa, \
        params.cell.wall_thickness_m
    t_start = time.perf_counter()
    w, s = _make_wall(params, rest_radius, imperfection, imperfection_kind, seed, self_contact)
    omega = math.sqrt(12.0 * w.g_t * w.area_rest / (w.mass * s.x.shape[0] * rest_radius**2))
    wall_k, p_c = 4.0 * w.g_t / rest_radius, _closed_forms(w, g, t0)[1]  # wall_k: V dP/dV of the wall at rest
    ctl = dict(rate=rate, period=2.0 * math.pi / omega, damping=2.0 * damping_ratio * omega, drop=drop,
               k_control=control_stiffness * wall_k, p_floor=0.1 * p_c if p_c > 0.0 else 3e-3 * wall_k,
               p_slow=slow_from * p_c, post_strain=post_strain, hold_periods=hold_periods, max_strain=max_strain,
               cfl=cfl, record_every=record_every, max_steps=max_steps if max_steps is not None else 10**9)
    run = _deflate(w, s, ctl)
    level = params.resolution.wall_subdivisions
    info = dict(ctl, level=level, n_wall=s.x.shape[0], G=g, T0=t0, rest_radius=rest_radius, kappa=w.kappa,
                mean_bond=rest_radius * icosphere_bond_length_stats(level)[2], imperfection=imperfection,
                imperfection_kind=imperfection_kind, seed=seed, damping_ratio=damping_ratio, gamma=w.gamma,
                self_contact=w.contact, neighbour_rebuilds=s.rebuilds, **run["info"])
    return _result(w, s, run, info, time.perf_counter() - t_start)


def _deflate(w: _Wall, s: _State, ctl: dict) -> dict:
    """The volume-controlled path: records, p_max and the buckling detection (see run_buckling)."""
    t = strain = factor = 0.0
    stop, t_reached, buckled = ctl["max_strain"], None, False
    vol, p = _forces(w, s, w.v_rest, ctl["k_control"])
    dt = _time_step(w, s, ctl["cfl"])
    rec, best, step, dts = [(0.0, vol / w.v_rest, p)], (-math.inf, 1.0, 0.0), 0, 0.0
    while step < ctl["max_steps"]:
        _half_kick(w, s, dt, ctl["damping"])
        drift(s.x, s.v, dt, 0)
        t += dt
        goal = 1.0 if best[0] >= ctl["p_slow"] and not buckled else FAST  # rate factor, changed smoothly
        factor += (goal - factor) * min(1.0, dt / (RAMP_PERIODS * ctl["period"]))
        strain = min(strain + factor * ctl["rate"] * dt / ctl["period"], stop)
        vol, p = _forces(w, s, w.v_rest * (1.0 - strain), ctl["k_control"])
        _half_kick(w, s, dt, ctl["damping"])
        step, dts = step + 1, dts + dt
        dt = _time_step(w, s, ctl["cfl"])
        if not math.isfinite(p):
            raise FloatingPointError(f"buckling run diverged at step {step}")
        if p > best[0]:
            best = (p, vol / w.v_rest, strain)
        if not buckled and best[0] > ctl["p_floor"] and p < (1.0 - ctl["drop"]) * best[0]:
            buckled, stop = True, strain + ctl["post_strain"]
        if step % ctl["record_every"] == 0:
            rec.append((t, vol / w.v_rest, p))
        if strain >= stop:
            t_reached = t if t_reached is None else t_reached
            if not buckled or t - t_reached >= ctl["hold_periods"] * ctl["period"]:
                break
    rec.append((t, vol / w.v_rest, p))
    return dict(path=np.array(rec), best=best, buckled=buckled, steps=step,
                info=dict(dt_mean=dts / max(step, 1), strain_at_p_max=best[2], final_strain=strain))


def _uniform_compression(w: _Wall, path: np.ndarray, p_max: float, p_slow: float) -> tuple[float, float]:
    """(law_ratio, slope) of the path before the snap (BucklingResult)."""
    pre = path[: int(np.argmax(path[:, 2])) + 1]
    lam, p = np.cbrt(pre[:, 1]), pre[:, 2]
    slow = (p > max(0.1 * p_max, 1.05 * p_slow)) & (p < 0.8 * p_max)
    fast = (p > 0.1 * p_max) & (p < min(0.95 * p_slow, 0.6 * p_max))
    p_law = -2.0 * w.g_t * w.area_rest / (3.0 * w.v_rest) * (lam - lam**-5)
    law = float(np.median(p[slow] / p_law[slow])) if np.count_nonzero(slow) >= 3 else math.nan
    fit = -np.polyfit(lam[fast], p[fast], 1)[0] * w.rest_radius / w.g_t if np.count_nonzero(fast) >= 3 else math.nan
    return law, float(fit)


def _closed_forms(w: _Wall, g: float, t0: float) -> tuple[float, float, float, float]:
    """(Y, p_c, ℓ_b, ℓ_b of the spec's form with ν = 1/3) of the wall (p_c, ℓ_b NaN without bending)."""
    young = network_moduli(g, t0)[0]
    p_c = classical_buckling_pressure(w.kappa, young, w.rest_radius) if w.kappa > 0.0 else math.nan
    ell = buckling_wavelength(w.kappa, young, w.rest_radius) if w.kappa > 0.0 else math.nan
    return young, p_c, ell, 2.0 * math.pi * math.sqrt(w.rest_radius * t0) / (12.0 * (1.0 - 1.0 / 9.0)) ** 0.25


def _result(w: _Wall, s: _State, run: dict, info: dict, wall_time: float) -> BucklingResult:
    """Closed forms, shape checks and the result record."""
    young, p_c, ell, ell_spec = _closed_forms(w, info["G"], info["T0"])
    path, (p_max, v_at, _) = run["path"], run["best"]
    x = s.x.copy()
    dimples, sizes = count_dimples(x, w.bonds, w.hinges)
    info.update(young_2d=young, nu_2d=1.0 / 3.0, p_c=p_c)
    return BucklingResult(path[:, 0], path[:, 1], path[:, 2], p_max, v_at, p_c, p_max / p_c, ell / info["mean_bond"],
                          ell_spec / info["mean_bond"], *_uniform_compression(w, path, p_max, info["p_slow"]),
                          run["buckled"], run["steps"], wall_time, x, w.triangles,
                          wall_self_intersections(x, w.triangles).count, dimples, sizes, info)


def count_dimples(x, bonds, hinges, min_size: int = 3) -> tuple[int, list[int]]:
    """Inverted regions of the wall: connected sets (over bonds) of at least ``min_size`` vertices
    whose incident hinges have a negative mean dihedral angle (eq. B1: θ < 0 where the wall is
    concave seen from outside). Returns (count, sizes largest first)."""
    xx, theta = np.ascontiguousarray(x, dtype=np.float64), np.empty(hinges.shape[0])
    hinge_angles(xx, 0, np.ascontiguousarray(hinges, dtype=np.int64), theta)
    n, ends = xx.shape[0], np.concatenate([hinges[:, 0], hinges[:, 1]])
    inverted = np.bincount(ends, np.tile(theta, 2), n) < 0.0
    parent = np.arange(n)

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in bonds[inverted[bonds[:, 0]] & inverted[bonds[:, 1]]]:
        ra, rb = root(a), root(b)
        parent[max(ra, rb)] = min(ra, rb)
    counts = np.unique([root(i) for i in np.flatnonzero(inverted)], return_counts=True)[1]
    sizes = sorted((int(c) for c in counts if c >= min_size), reverse=True)
    return len(sizes), sizes
