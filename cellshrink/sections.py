"""The config sections, one frozen dataclass each, every key declared once (:func:`param`).

A key's default, unit, one-line doc and bounds or choices are its declaration here; section and
key names are the config's (``[cell] diameter_m = 150e-6`` …). The model's sections form
:class:`~cellshrink.params.ModelParams`; ``[sweep]`` and ``[output]`` are read by
:mod:`cellshrink.config`. The defaults of the common parameters follow docs/model.md §2; the
per-food values (the cell and a few solver settings) come from :mod:`cellshrink.foods` (``[cell]``
defaults to the apple preset). ``docs/parameters.md`` is generated from these declarations
(``python scripts/parameters_doc.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .declare import param
from .foods import food_names, food_preset

_APPLE = food_preset("apple")


def _food_choices() -> tuple[str, ...]:
    return (*food_names(), "custom")


@dataclass(frozen=True)
class CellSpec:
    """Per-food cell properties (§2)."""

    food: str = param("apple", "label of the cell values: the top-level food, or custom for cell values "
                      "changed from its preset", choices=_food_choices)
    diameter_m: float = param(_APPLE["diameter_m"], "fresh cell diameter D0 (§2)", unit="m", gt=0.0, le=1e-2)
    wall_thickness_m: float = param(_APPLE["wall_thickness_m"], "cell-wall thickness T0, fixed (§2, §5)",
                                    unit="m", gt=0.0)
    wall_shear_modulus_pa: float = param(_APPLE["wall_shear_modulus_pa"], "shear modulus G of the neo-Hookean "
                                         "wall (§2, eq. W1)", unit="Pa", gt=0.0)
    turgor_fresh_pa: float = param(_APPLE["turgor_fresh_pa"], "turgor pressure P_T0 of the fresh cell; sets "
                                   "the fresh wall stretch λ_fresh (§2, §3)", unit="Pa", gt=0.0)


@dataclass(frozen=True)
class FluidSpec:
    """The cell sap, a weakly compressible SPH fluid (§4)."""

    density_kg_m3: float = param(1000.0, "rest density ρ0 of the fluid (§2, eq. F3)", unit="kg/m³", gt=0.0)
    modulus_pa: float = param(20e6, "artificial compression modulus K of the equation of state; sets the "
                              "sound speed √(K/ρ0) and so the time step (eq. F3)", unit="Pa", gt=0.0)
    viscosity_pa_s: float = param(0.1, "dynamic viscosity μ that damps sloshing (eq. F5)", unit="Pa s", gt=0.0)


@dataclass(frozen=True)
class WallSpec:
    """The wall: a network of DEM particles and bonds (§5)."""

    damping_ratio: float = param(4.8, "bond dashpot (W3): damping ratio ζ of a bond's small-strain oscillator, "
                                 "the same for every food and wall level (D11; 4.80 is the published "
                                 "γ = 5e-6 N s/m of the apple wall at n = 4)", ge=0.0, le=100.0)
    damping_n_s_m: float = param(0.0, "absolute per-bond dashpot γ instead of damping_ratio if > 0 (W3, D11)",
                                 unit="N s/m", ge=0.0)
    permeability_m_pa_s: float = param(2.5e-6, "water permeability L_p of the wall: how fast sap crosses it "
                                       "(§2, eq. T1)", unit="m/(Pa s)", gt=0.0)
    mass_fraction: float = param(0.1, "total wall mass, × ρ0 π D0³/6 (the mass of water filling the fresh "
                                 "cell) (§2)", gt=0.0)
    dashpot: str = param("implicit", "bond dashpot integrated implicitly (exact decay per half kick) or as an "
                         "explicit force, which adds the limit Δt < m_w/(4γ) (W3, D11)",
                         choices=("implicit", "explicit"))
    bending: bool = param(True, "discrete-shell bending of the wall (§5, eqs. B1–B6)")
    bending_rigidity_j: float = param(0.0, "bending rigidity κ if > 0; else κ = G T0³/3 (§5, eq. B2)", unit="J",
                                      ge=0.0)
    bending_floor: float = param(0.0, "smallest intrinsic length ℓ = R_r γ^(−1/4) of the wall, × mean rest bond: "
                                 "where κ leaves ℓ shorter it is raised to 4 G T0 (f·b)⁴/R_r², so that the mesh "
                                 "resolves the rim of a dimple (0: off; 1 lets the level-4 apple wall form one "
                                 "dimple, docs/verification.md, Mirror buckling)", ge=0.0, le=4.0)
    self_contact: bool = param(True, "wall self-contact: non-bonded wall particles repel, so a folded wall "
                               "cannot pass through itself (§11.5, eqs. SC1, SC2)")
    self_contact_exclusion: int = param(1, "wall particles more than this many bonds apart feel self-contact "
                                        "(1: all but the bonded neighbours, D12; 2: the specification's wording)",
                                        ge=1, le=2)
    self_contact_range: float = param(1.0, "self-contact range d_c, in mean rest bonds (eq. SC1)", gt=0.0, le=2.0)
    self_contact_gap: float = param(0.6, "self-contact strength: two sheets pressed by P_T0 stay at least "
                                    "this × d_c apart (eq. SC2)", ge=0.3, le=0.8)
    imperfection: float = param(0.05, "rms random radial displacement of each wall particle, × mean rest bond, "
                                "drawn from numerics.seed, of a state laid out as a compressed sphere, so that "
                                "it buckles from a known imperfection (§11.7; drying.below_rest = quench)",
                                ge=0.0, le=0.5)
    bump_depth: float = param(1.0, "depth of the smooth inward bump in the stress-free shape of a wall that "
                              "descends below its rest size, × T0 (the physical imperfection of §12.1; 0: none)",
                              ge=0.0, le=100.0)
    bump_width: float = param(1.5, "1/e half-width of that bump, × mean rest bond", gt=0.0, le=20.0)
    contraction: str = param("none", "shrinkage of the wall's rest size as the cell dries: linear scales rest "
                             "lengths by 1 − c(1 − X_n) (§5)", choices=("none", "linear"))
    contraction_coefficient: float = param(0.0, "c of the linear wall contraction (§5)", ge=0.0, lt=1.0)


@dataclass(frozen=True)
class ContactSpec:
    """The wall–fluid contact force that keeps the fluid inside the wall (§6)."""

    r0_factor: float = param(1.0, "contact distance r0, × the fluid spacing Δ (eq. C1)", ge=1.0, le=3.0)
    rc_factor: float = param(1.5, "contact cutoff r_c, × r0 (eq. C1)", gt=1.0, le=3.0)
    standoff: float = param(0.7, "design stand-off d* of a fluid particle from the wall, × r0 (eq. C3)",
                            ge=0.3, lt=1.0)
    attraction_ratio: float = param(0.1, "attraction strength D_att / D_rep (eq. C1)", ge=0.0, le=0.2)
    r0_follows_wall: bool = param(True, "where the shrinking fluid spacing would break the containment rule "
                                  "(a dried cell whose wall no longer shrinks with it), r0 follows the wall: "
                                  "r0 = 1.7 × longest bond/√3 (§11.8)")
    design_pressure: str = param("fresh", "pressure D_rep is designed for (eq. C3): fresh = P_T0, or ambient "
                                 "= p_a below the wall's rest size (D14)", choices=("fresh", "ambient"))
    descent_design: str = param("ambient", "pressure D_rep is designed for in a state reached by the slow route "
                                "once its wall is released (§12.1, drying.descent_settle): ambient = p_a, the "
                                "pressure its fluid holds (D14), or as = as contact.design_pressure; while the "
                                "wall is held it is designed as contact.design_pressure (docs/model.md §13)",
                                choices=("ambient", "as"))


@dataclass(frozen=True)
class ResolutionSpec:
    """Particle resolution: wall level and fluid spacing (§3, §12)."""

    wall_subdivisions: int = param(4, "icosphere level n of the wall: 10·4ⁿ + 2 particles (4: 2562) (§3)",
                                   ge=1, le=7)
    fluid_subdivisions: int = param(4, "the fluid spacing follows the mean wall bond of level "
                                    "min(wall_subdivisions, fluid_subdivisions): a wall finer than level 4 "
                                    "keeps the level-4 fluid unless this is raised too (§3, §12)", ge=1, le=7)
    fluid_spacing_m: float = param(0.0, "explicit fluid spacing Δ at D0 if > 0, instead of "
                                   "fluid_spacing_factor (§3)", unit="m", ge=0.0)
    fluid_spacing_factor: float = param(1.15, "fluid spacing Δ, × the mean wall bond at D0 of that level (§3)",
                                        gt=0.0)
    smoothing_eta: float = param(1.3, "smoothing length h = η × the particle spacing (§4)", ge=1.0, le=2.5)
    layout_gap: float = param(0.54, "gap between the outer fluid shell and the wall at the layout, × Δ "
                              "(§3, D4)", ge=0.3, le=1.5)
    layout_min_neighbours: int = param(0, "a fluid point laid out in a descended wall with fewer other points "
                                       "within 1.5 Δ is dropped, again until none is left (0 = off): the isolated "
                                       "points in the thin wedge at a dimple's rim (§12.1, measured in "
                                       "docs/verification.md)", ge=0, le=12)
    buckled_spacing: float = param(0.0, "a buckling state's fluid spacing at least this × Δ0 (0 = off; §11.8, "
                                   "measured in docs/verification.md)", ge=0.0, le=1.0)


@dataclass(frozen=True)
class NumericsSpec:
    """Solver details: kernel, time step, density correction, tensile guard, checks, seed (§4, §8)."""

    kernel: str = param("wendland_c2", "SPH kernel, support 2h (eq. S1)", choices=("wendland_c2", "cubic_spline"))
    cfl_acoustic: float = param(0.25, "time-step factor of the acoustic limit h/(c + v_max) (§8)", gt=0.0, le=1.0)
    cfl_viscous: float = param(0.125, "time-step factor of the viscous limit ρ0 h²/μ (§8)", gt=0.0, le=1.0)
    cfl_force: float = param(0.25, "time-step factor of the force limit √(h/a_max) (§8)", gt=0.0, le=1.0)
    cfl_spring: float = param(0.3, "time-step factor of the wall-spring limit √(m_w/k_t) (§8)", gt=0.0, le=1.0)
    cfl_contact: float = param(0.3, "time-step factor of the contact limit √(m/Σ|df/dr|) (§8)", gt=0.0, le=1.0)
    neighbour_skin: float = param(0.1, "neighbour-list skin, × the fluid spacing Δ (§8)", ge=0.0, le=2.0)
    continuity: str = param("corrected", "continuity equation: kernel-corrected (eq. F2c, D8) or standard "
                            "(eq. F2)", choices=("corrected", "standard"))
    density_correction: str = param("shepard", "shepard (eq. F6, every shepard_every steps), shepard_above_rest "
                                    "(F6 except in the states that buckle, whose fluid is under tension), delta "
                                    "(δ-SPH diffusion, F7), none",
                                    choices=("shepard", "shepard_above_rest", "delta", "none"))
    shepard_every: int = param(20, "steps between Shepard re-normalisations (eq. F6)", ge=1)
    delta_coefficient: float = param(0.1, "δ of the δ-SPH density diffusion (eq. F7)", ge=0.0, le=1.0)
    negative_pressure: str = param("artificial", "tensile-instability guard (§4, eq. F8): artificial = Monaghan's "
                                   "artificial pressure on negative pressures (eq. F8, strength tensile_eps); "
                                   "clamp = pressures below pressure_floor_pa clamped in the momentum equation; "
                                   "none = the raw equation of state", choices=("artificial", "clamp", "none"))
    tensile_eps: float = param(0.2, "strength ε of the artificial pressure (eq. F8)", ge=0.0, le=1.0)
    pressure_floor_pa: float = param(0.0, "pressure floor of negative_pressure = clamp (§4)", unit="Pa")
    background_pressure_ratio: float = param(4.0, "ambient pressure p_a below the wall's rest size, in the fluid "
                                             "and on the outside of the wall, × the wall's buckling pressure p_c "
                                             "(eq. A1, D13)", ge=0.0)
    background_pressure_pa: float = param(0.0, "ambient pressure p_a if > 0, instead of "
                                          "background_pressure_ratio (eq. A1, D13)", unit="Pa", ge=0.0)
    escape_check_every: int = param(500, "steps between the checks that no fluid particle is outside the wall "
                                    "(exact winding number; §8)", ge=1)
    intersection_check_every: int = param(500, "steps between the checks that the wall triangulation does not "
                                          "cross itself; a crossing fails the state (§5)", ge=1)
    seed: int = param(0, "random seed of the fluid lattice and of the wall imperfection (§3, §5)", ge=0)


@dataclass(frozen=True)
class DryingSpec:
    """How a dryness state is set (§7)."""

    mode: str = param("moisture", "moisture: each state holds X_n × the fresh mass and its turgor is an output "
                      "(§7, §11.1); turgor: the seed study's mode, P_n = P_T0·X_n drives the transfer (it cannot "
                      "reach below X/X0 = 1/λ_fresh³, where the wall is back at rest)",
                      choices=("moisture", "turgor"))
    turgor_law: str = param("linear", "law of the target turgor in turgor mode; linear: P_n = P_T0·X_n (eq. T1)",
                            choices=("linear",))
    start: str = param("estimate", "where a dried state starts: estimate (its spherical estimate), fresh (the "
                       "fresh layout), previous (the steady particles of the state before it: the drying path), "
                       "path_below_rest (the estimate above the wall's rest size, the drying path for the states "
                       "that buckle)", choices=("estimate", "fresh", "previous", "path_below_rest"))
    transfer_acceleration: float = param(4.0, "acceleration a of the water transfer through the wall (eq. T1, "
                                         "D5)", gt=0.0, le=1000.0)
    turgor_filter: float = param(0.125, "time constant of the turgor low-pass filter, × τ_eff (turgor mode, "
                                 "D2)", gt=0.0, le=1.0)
    moisture_time_s: float = param(0.0, "relaxation time τ_m of the moisture mode if > 0; else τ_fresh/a "
                                   "(eq. T2)", unit="s", ge=0.0)
    below_rest: str = param("descent", "how a state below the wall's rest size is reached when it would start "
                            "from its estimate (§12.1): quench (laid out as a sphere already smaller than the rest "
                            "size, with the random imperfection wall.imperfection: a fast quench), descent (the "
                            "slow route: the wall alone lowered under volume control from its rest shape to the "
                            "volume of the state's water, then filled with the fluid, docs/model.md §13; the default)",
                            choices=("quench", "descent"))
    descent_rate: float = param(2e-3, "volume the descent removes per breathing period T_b = 2π/ω_b of the wall, "
                                "× its rest volume (§12.1)", gt=0.0, le=0.1)
    descent_onset_rate: float = param(2.5e-4, "the same, from the moment the wall's pressure exceeds "
                                      "drying.descent_onset_from × p_c until it snaps into its first dimple (§12.1)",
                                      gt=0.0, le=0.1)
    descent_onset_from: float = param(0.4, "where the onset rate starts, × the classical buckling pressure p_c",
                                      gt=0.0, le=10.0)
    descent_hold: float = param(20.0, "breathing periods the descended wall is held at its final volume before "
                                "the fluid is laid out (§12.1)", ge=0.0)
    descent_damping: float = param(0.1, "damping ratio ζ of the descent's mass-proportional damping 2ζω_b, on "
                                   "top of the bond dashpot (§12.1)", ge=0.0, le=10.0)
    descent_gamma: float = param(3e4, "largest Föppl–von Kármán number γ = Y R_r²/κ of the wall while it "
                                 "descends: a thinner wall descends with κ raised to Y R_r²/γ (one dimple forms "
                                 "and grows; the thin wall crumples at its onset) and has it lowered to its own κ "
                                 "at the state's volume over drying.descent_release breathing periods (§12.1, "
                                 "docs/model.md §13; 0: descend at the wall's own κ)", ge=0.0, le=1e9)
    descent_layer: float = param(0.28, "thickness of the layer next to the wall that the fluid leaves empty, × "
                                 "the state's fluid spacing: the descent ends at the water's own volume "
                                 "(mass/ρ0) plus this layer over the wall's rest area, near the volume the fluid "
                                 "will hold the wall at (a calibration: the released fluid holds it at 0.18-0.20, "
                                 "apple and grape X/X0 = 0.1 at level 4; laid out below 0.28 the held fluid left "
                                 "the apple wall; docs/verification.md; 0: the spherical estimate's volume)",
                                 ge=0.0, le=2.0)
    descent_settle: float = param(3.0, "breathing periods the descended wall is held in place after the fluid is "
                                  "laid out inside it, while the fluid settles: released at once, the layout's "
                                  "pressure transient (10-100 kPa against the thin wall's p_c of 0.4-2.5 kPa) "
                                  "blows the dimple out within a thousand steps (docs/model.md §13)", ge=0.0,
                                  le=1e3)
    descent_settle_contact: float = param(5.0, "while the descended wall is held, the wall-fluid contact is "
                                          "designed for this × contact.design_pressure's pressure: at 1 the "
                                          "layout's load on a deep cup (2.2 × P_T0 on carrot 0.1) pushes fluid "
                                          "through the inverted sheet within 100 steps (docs/verification.md)",
                                          ge=1.0, le=100.0)
    descent_soften: float = param(1.5, "breathing periods at the end of the hold (drying.descent_settle, at most "
                                  "all of it) over which the held wall's contact design is lowered "
                                  "geometrically to the released one, so that the fluid expands into the "
                                  "released contact's stand-off while the wall is still held: switched at once "
                                  "at the release, the held fluid (850 kPa on carrot 0.1) bursts through the "
                                  "wall within 100 steps (0: at once)", ge=0.0, le=1e3)
    descent_release: float = param(20.0, "breathing periods over which the raised κ of the descent is lowered to "
                                   "the wall's own, in 20 geometric steps, at the state's volume", ge=0.0, le=1e3)


@dataclass(frozen=True)
class SteadySpec:
    """When a state counts as settled (§8)."""

    window_tau: float = param(1.0, "length of the averaging window, × the state's transfer time τ_eff (§8)",
                              gt=0.0)
    min_window_s: float = param(10e-6, "shortest averaging window (§8)", unit="s", ge=0.0)
    tol_mass: float = param(1e-3, "largest relative change of the mean fluid mass between two windows (§8)",
                            gt=0.0, le=1.0)
    tol_volume: float = param(5e-4, "largest relative change of the mean enclosed volume between two windows "
                              "(§8)", gt=0.0, le=1.0)
    tol_pressure: float = param(5e-3, "largest change of the mean turgor between two windows, of P_n (§8)",
                                gt=0.0, le=1.0)
    tol_target: float = param(5e-3, "turgor mode: largest distance of the mean turgor from P_n, of P_n (§8)",
                              gt=0.0, le=1.0)
    v_rms_tol_m_s: float = param(0.05, "largest mean fluid v_rms over the trailing window of a settled state (§8)",
                                 unit="m/s", gt=0.0)
    max_steps: int = param(200_000, "step budget of a state; a state that reaches it is not converged (§8)", ge=1)
    min_windows: int = param(2, "windows of simulated time before the steady test can pass (§8)", ge=2)
    tests_per_window: int = param(4, "the test runs every window/tests_per_window of simulated time, on the two "
                                  "trailing windows (§8)", ge=1, le=64)
    sphere_window: float = param(0.6, "the window of a state that settles in place (at its target mass from the "
                                 "start, no buckling) is sphere_window × window_tau transfer times: above the "
                                 "slowest shape-mode period (D15)", gt=0.0, le=1.0)


# ----------------------------------------------------------------------------- [sweep], [output]
DEFAULT_STATES = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)


@dataclass(frozen=True)
class SweepOptions:
    """The dryness states of the sweep."""

    # declares [sweep]; a resolved config holds the states as cellshrink.config.RunConfig.states
    states: tuple = param(DEFAULT_STATES, "the dryness states to simulate, as nominal X/X0, run and numbered in "
                          "this order; 1.0 is the fresh state every other state is normalised by (§7)",
                          allowed="a list of distinct numbers in (0, 1] containing 1.0")


@dataclass(frozen=True)
class OutputOptions:
    """Output: snapshots, checkpoints, threads (not part of a state's config hash)."""

    dump_every: int = param(0, "steps between particle snapshot dumps; 0 = final state only", ge=0)
    checkpoint_every_s: float = param(300.0, "wall-clock seconds between restart checkpoints; 0 = only on stop",
                                      unit="s", ge=0.0)
    threads_per_worker: int = param(1, "numba threads per state process (states run in parallel, one process "
                                    "each)", ge=1, le=1024)
