"""Floquet modes: unfolding, damping ratios, names from state roles, tracking (issue 12).

References (independent of the code under test):

- Constant coefficients: the Floquet exponents of x' = A0 x are the eigenvalues of A0
  (numpy's eig) whatever period the system is given; for the oscillator
  x'' + 2 zeta w x' + w^2 x = 0 they are -zeta w +- j w sqrt(1 - zeta^2).
- Rigid flapping blade with a centre spring in hover (Johnson, Rotorcraft
  Aeromechanics, 2013, ch. 5; Bramwell, Helicopter Dynamics, ch. 5): in the rotating
  frame beta'' + (gamma/8) Omega beta' + nu^2 Omega^2 beta = 0, so
  lambda = -(gamma/16) Omega +- j Omega sqrt(nu^2 - (gamma/16)^2) and zeta = gamma/(16 nu).
  Four identical blades in multiblade coordinates (Johnson sec. 15.4.3): collective and
  differential modes at lambda, cyclic modes at lambda + j Omega (progressing) and
  lambda - j Omega (regressing).
- The same blades on a hub that reacts to the collective and cyclic flapping with the
  moments -kappa0 Omega^2 beta_0 and -kappa1 Omega^2 (beta_1c cos psi_b + beta_1s sin psi_b)
  per blade (a synthetic coupling, constant in multiblade coordinates): collective at
  nu0^2 = nu^2 + kappa0, cyclic at nu1^2 = nu^2 + kappa1, differential at nu; the
  rotating-frame modes are then distinct, with inter-blade phases 0, +-1 and 2.
- Rigid blade in forward flight (Johnson, Rotorcraft Aeromechanics, sec. 5.x; Peters &
  Hohenemser 1971):
  beta'' + gamma (1/8 + mu sin(psi)/6) beta' + (nu^2 + gamma (mu cos(psi)/6
  + mu^2 sin(2 psi)/8)) beta = 0 (psi derivatives): periodic coefficients, where the
  monodromy and Hill methods are two independent algorithms for the same exponents.
- Repeated exponents (the progressing and regressing modes of the coupled rotor in the
  rotating frame, m = -1 and +1, share an exponent; so do the folded cyclic exponents
  in the fixed frame): the names must be those of the closed form whatever the
  eigen-solver's basis of the eigenspace, i.e. for every sample count of the
  linearization and for a basis mixed at random; the blade relabelling that makes the
  basis canonical is checked against the multiblade matrices of the Coleman transform
  (symrotor.core.mbc: z' = T1^-1 P T1 z for the blade permutation P).
"""

import pickle

import casadi as ca
import numpy as np
import pytest

from symrotor.core.mbc import frame_period, mbc_matrices
from symrotor.core.model import BladeCoordinates, SymbolicModel
from symrotor.core.roles import StateRole, blade_relabelling, name_mode
from symrotor.dynamics.linearization import PeriodicOrbit, linearize
from symrotor.periodic import MonodromySolver, PeriodicSystem
from symrotor.periodic.floquet import PeriodicVectors
from symrotor.periodic.modes import ModeTable, mac, track_modes

OMEGA = 40.0     # rotor speed [rad/s]
LOCK = 5.5       # Lock number gamma
NU = 1.4         # rotating flap frequency [/rev] (stiff centre spring)
N_BLADES = 4
RTOL = 1e-9      # monodromy target (PeriodicSystem.floquet default)


def flap_rotor(mu: float = 0.0, kappa=(0.0, 0.0), n_blades: int = N_BLADES) -> SymbolicModel:
    """Rigid centre-spring flapping blades (module docstring), rotating frame, roles."""
    n = n_blades
    x, u, t = ca.SX.sym("x", 2 * n), ca.SX.sym("u", 0), ca.SX.sym("t")
    psis = [OMEGA * t + 2 * np.pi * b / n for b in range(n)]
    beta0 = sum(x[b] for b in range(n)) / n
    beta1c = 2 / n * sum(x[b] * ca.cos(psis[b]) for b in range(n))
    beta1s = 2 / n * sum(x[b] * ca.sin(psis[b]) for b in range(n))
    rates = []
    for b, psi in enumerate(psis):
        damping = LOCK * (1 / 8 + mu * ca.sin(psi) / 6)
        stiffness = NU**2 + LOCK * (mu * ca.cos(psi) / 6 + mu**2 * ca.sin(2 * psi) / 8)
        hub = kappa[0] * beta0 + kappa[1] * (beta1c * ca.cos(psi) + beta1s * ca.sin(psi))
        rates.append(-damping * OMEGA * x[n + b] - OMEGA**2 * (stiffness * x[b] + hub))
    f = ca.Function("f", [x, u, t], [ca.vertcat(x[n:], *rates)])
    g = ca.Function("g", [x, u, t], [ca.SX.zeros(0)])
    names = tuple(f"flap1_b{b}" for b in range(n)) + tuple(f"flap1_b{b}_dot" for b in range(n))
    roles = tuple(StateRole("blade", "flap", 1, rate=r).on_blade(b)
                  for r in (False, True) for b in range(n))
    return SymbolicModel(f, g, names, (), (), frame="rotating", rotor_speed=OMEGA,
                         n_blades=n, blades=(BladeCoordinates(tuple(range(n)),
                                                              tuple(range(n, 2 * n)),
                                                              "flap1"),),
                         state_roles=roles, name=f"flap_rotor_mu{round(100 * mu)}")


HUB = (0.3, 0.6)  # kappa0, kappa1 of the coupled rotor


def linear_rotor(frame: str, mu: float = 0.0, kappa=(0.0, 0.0), samples_per_rev=None):
    model = flap_rotor(mu, kappa)
    t_rev = 2 * np.pi / OMEGA
    orbit = PeriodicOrbit(lambda t: np.zeros(model.n_states), [], t_rev, "rotating")
    n = None if samples_per_rev is None else \
        round(samples_per_rev * frame_period(frame, N_BLADES, OMEGA) / t_rev)
    return linearize(model, orbit, frame, n_samples=n)


def hover_closed_form(kappa: float = 0.0):
    sigma = -LOCK / 16 * OMEGA
    omega_d = OMEGA * np.sqrt(NU**2 + kappa - (LOCK / 16) ** 2)
    return sigma, omega_d


# ----------------------------------------------------------------- constant coefficients


@pytest.mark.parametrize("method", ["monodromy", "hill"])
def test_constant_system_with_short_period_gets_its_eigenvalues_back(method):
    # Oscillators at 20, 50 and 300 rad/s given with T = 0.05 s: w/2 = 62.8 rad/s, so
    # the 300 rad/s mode folds to 300 - 2 w = 48.7 rad/s in the strip.
    pairs = [(20.0, 0.05), (50.0, 0.01), (300.0, 0.003)]
    A = np.zeros((6, 6))
    for k, (w, z) in enumerate(pairs):
        A[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[0.0, 1.0], [-w**2, -2 * z * w]]
    system = PeriodicSystem.from_coefficients(A, period=0.05)
    fl = system.floquet(method)
    assert np.max(np.abs(fl.exponents.imag)) <= np.pi / 0.05 + 1e-9  # folded, as before
    table = fl.modes()
    assert isinstance(table, ModeTable) and len(table) == 3  # complex pairs once
    expected = sorted(np.linalg.eigvals(A), key=lambda e: (-e.real, e.imag))
    expected = [e for e in expected if e.imag > 0]
    # Monodromy: relative multiplier error <= rtol -> exponent error <= rtol / T;
    # Hill (constant A): exact up to the eigensolver's round-off.
    tol = RTOL / 0.05 * 10
    np.testing.assert_allclose(table.exponents, expected, rtol=0, atol=tol)
    for mode, (w, z) in zip(table, sorted(pairs, key=lambda p: p[0] * p[1]), strict=True):
        assert mode.imag == pytest.approx(w * np.sqrt(1 - z**2), abs=tol)
        assert mode.damping_ratio == pytest.approx(z, abs=tol / w)
        assert mode.frequency_hz == pytest.approx(mode.imag / (2 * np.pi))
        assert mode.frequency_per_rev is None  # no rotor


def test_records_have_the_keys_of_the_floquet_json():
    A = np.array([[0.0, 1.0], [-100.0, -1.0]])
    table = PeriodicSystem.from_coefficients(A, period=0.1, state_names=("x", "v")) \
        .floquet().modes()
    (record,) = table.records()
    assert list(record) == ["name", "real", "imag", "frequency_hz", "frequency_per_rev",
                            "damping_ratio", "dominant_states"]
    assert {d["state"] for d in record["dominant_states"]} == {"x", "v"}
    assert sum(d["participation"] for d in record["dominant_states"]) == pytest.approx(1.0)


# ---------------------------------------------------------------- the flapping blade


def test_rotating_frame_flap_frequency_and_damping_closed_form():
    sigma, omega_d = hover_closed_form()
    table = linear_rotor("rotating").floquet().modes()
    assert table.frame == "rotating" and len(table) == N_BLADES
    tol = RTOL * OMEGA  # exponent error <= rtol / T with T = 2 pi / Omega (and margin)
    for mode in table:
        assert mode.real == pytest.approx(sigma, abs=tol)
        assert mode.imag == pytest.approx(omega_d, abs=tol)
        assert mode.frequency_per_rev == pytest.approx(omega_d / OMEGA, abs=tol / OMEGA)
        assert mode.damping_ratio == pytest.approx(LOCK / (16 * NU), abs=1e-8)
    # One exponent, four modes (the eigenspace of the four blades): one per inter-blade
    # phase index, each with its own fixed-frame frequency.
    fixed = {"collective flap1": omega_d, "differential flap1": omega_d,
             "progressing flap1": omega_d + OMEGA, "regressing flap1": omega_d - OMEGA}
    assert sorted(table.names) == sorted(fixed)
    for name, w in fixed.items():
        assert abs(table[name].fixed_frame_exponent.imag) == pytest.approx(w, abs=tol)


@pytest.mark.parametrize("method", ["monodromy", "hill"])
def test_fixed_frame_progressing_and_regressing_flap_named_so(method):
    sigma, omega_d = hover_closed_form()
    plant = linear_rotor("fixed")
    assert plant.period == pytest.approx(np.pi / OMEGA)  # T_rev / 2 for four blades
    table = plant.floquet(method).modes()
    tol = RTOL * OMEGA
    prog, reg = table["progressing flap1"], table["regressing flap1"]
    assert prog.imag == pytest.approx(omega_d + OMEGA, abs=tol)
    assert reg.imag == pytest.approx(omega_d - OMEGA, abs=tol)
    for mode in (prog, reg):
        assert mode.real == pytest.approx(sigma, abs=tol)
        assert mode.damping_ratio == pytest.approx(-sigma / abs(mode.exponent), rel=1e-8)
    assert prog.frequency_per_rev == pytest.approx(omega_d / OMEGA + 1, abs=tol / OMEGA)
    # Collective and differential: the rotating-frame frequency, unshifted.
    others = [m for m in table if m.name not in ("progressing flap1", "regressing flap1")]
    assert len(others) == 2
    for mode in others:
        assert mode.imag == pytest.approx(omega_d, abs=tol)
    # The folded exponents could not tell these apart: progressing and regressing both
    # fold to omega_d - Omega and the collective to omega_d - 2 Omega (w = 2 Omega).
    assert np.unique(np.round(np.abs(plant.floquet(method).exponents.imag), 6)).size == 2


def test_monodromy_and_hill_give_the_same_modes_in_forward_flight():
    plant = linear_rotor("fixed", mu=0.3, kappa=HUB)
    assert plant.n_harmonics > 0  # periodic coefficients
    mono = plant.floquet("monodromy", rtol=1e-11).modes()
    hill = plant.floquet("hill", harmonics=12).modes()
    assert sorted(mono.names) == sorted(hill.names)
    for mode in mono:
        other = hill[mode.name]
        assert mode.imag == pytest.approx(other.imag, abs=1e-6 * max(1.0, mode.imag))
        assert mode.damping_ratio == pytest.approx(other.damping_ratio, abs=1e-6)
        assert mode.harmonic_shift == other.harmonic_shift or \
            abs(mode.exponent - other.exponent) < 1e-6 * abs(mode.exponent)


@pytest.mark.parametrize("method", ["monodromy", "hill"])
@pytest.mark.parametrize("samples_per_rev", [24, 48, 96])
def test_coupled_hover_rotor_in_both_frames_closed_form(samples_per_rev, method):
    # Rotating frame: progressing and regressing share one exponent; fixed frame: their
    # folded exponents coincide (w = 2 Omega). Which basis of those eigenspaces the
    # eigen-solver returns depends on round-off, i.e. on the sample count of the
    # linearization (with 48 the names were once "regressing" twice).
    sigma = -LOCK / 16 * OMEGA
    tol = RTOL * OMEGA
    rotating = linear_rotor("rotating", kappa=HUB,
                            samples_per_rev=samples_per_rev).floquet(method).modes()
    fixed = linear_rotor("fixed", kappa=HUB,
                         samples_per_rev=samples_per_rev).floquet(method).modes()
    _, w0 = hover_closed_form(HUB[0])
    _, w1 = hover_closed_form(HUB[1])
    _, wd = hover_closed_form()
    rot = {"collective flap1": w0, "differential flap1": wd, "progressing flap1": w1,
           "regressing flap1": w1}
    fix = {"collective flap1": w0, "differential flap1": wd,
           "progressing flap1": w1 + OMEGA, "regressing flap1": w1 - OMEGA}
    for table, expected in ((rotating, rot), (fixed, fix)):
        assert sorted(table.names) == sorted(expected)
        for name, w in expected.items():
            assert table[name].imag == pytest.approx(w, abs=tol)
            assert table[name].real == pytest.approx(sigma, abs=tol)
    for name, w in fix.items():  # the rotating table's view of the fixed frame
        assert abs(rotating[name].fixed_frame_exponent.imag) == pytest.approx(w, abs=tol)


def test_rotating_frame_modes_report_their_fixed_frame_frequency():
    # In forward flight (mu = 0.3) lambda_rot - j m Omega of each rotating-frame mode
    # must be the exponent the fixed-frame analysis finds for the mode of that name.
    fixed = linear_rotor("fixed", mu=0.3, kappa=HUB).floquet().modes()
    rotating = linear_rotor("rotating", mu=0.3, kappa=HUB).floquet().modes()
    assert sorted(fixed.names) == sorted(rotating.names)
    for mode in rotating:
        ref = fixed[mode.name].exponent
        assert mode.fixed_frame_exponent == pytest.approx(ref, abs=1e-6 * abs(ref))
        assert mode.real == pytest.approx(ref.real, abs=1e-6)


# ------------------------------------------------------------------ repeated exponents


class ScrambledMonodromy(MonodromySolver):
    """The monodromy method, its eigenvectors mixed at random within each repeated
    exponent: another basis of the same eigenspaces, as another eigen-solver (or other
    round-off) may return. The periodic eigenvectors' harmonics are mixed with them
    (their sum over the harmonics is the unnormalized eigenvector at t = 0)."""

    seed = 0

    def _solve(self):
        log_abs, angle, vectors, n_steps, info, periodic = super()._solve()
        exponents = (log_abs + 1j * angle) / self.system.period
        rng = np.random.default_rng(self.seed)
        C = periodic.harmonics.copy()
        done = set()
        for i in range(exponents.size):
            same = np.nonzero(np.abs(exponents - exponents[i])
                              <= 1e-10 * abs(exponents[i]))[0]
            if same.size > 1 and i not in done:
                k = same.size
                U = rng.normal(size=(k, k)) + 1j * rng.normal(size=(k, k))
                C[:, :, same] = C[:, :, same] @ U
                done.update(same.tolist())
        V = C.sum(axis=0)
        return (log_abs, angle, V / np.linalg.norm(V, axis=0), n_steps, info,
                PeriodicVectors(C, periodic.orders, periodic.base))


def _blade_phase_purity(vectors, n_blades):
    """Per column, the largest share of the DFT over the blades (1: one phase index)."""
    v = vectors[:n_blades]  # the blade deflections of the rotating-frame flap rotor
    energy = np.abs(np.fft.fft(v, axis=0)) ** 2
    return np.max(energy, axis=0) / np.sum(energy, axis=0)


@pytest.mark.parametrize("frame, kappa", [("rotating", (0.0, 0.0)), ("rotating", HUB),
                                          ("fixed", (0.0, 0.0)), ("fixed", HUB)])
def test_a_random_basis_of_a_repeated_exponent_gives_the_same_table(frame, kappa):
    plant = linear_rotor(frame, kappa=kappa)
    reference = plant.floquet().modes()
    for seed in range(3):
        ScrambledMonodromy.seed = seed
        fl = plant.floquet(ScrambledMonodromy)
        assert fl.info["canonical_clusters"]  # the repeated exponents were found
        table = fl.modes()
        assert table.names == reference.names
        for mode, ref in zip(table, reference, strict=True):
            # The exponents are the solver's, the vectors the same up to a factor.
            assert mode.exponent == pytest.approx(ref.exponent, abs=RTOL * OMEGA)
            assert mode.fixed_frame_exponent == pytest.approx(ref.fixed_frame_exponent,
                                                              abs=RTOL * OMEGA)
            assert [s for s, _ in mode.dominant_states] == \
                [s for s, _ in ref.dominant_states]
            np.testing.assert_allclose([p for _, p in mode.dominant_states],
                                       [p for _, p in ref.dominant_states], atol=1e-9)
            assert mac(mode.shape, ref.shape) == pytest.approx(1.0, abs=1e-9)
    if frame == "rotating":
        # Without the canonical basis the mixed vectors have no single phase index.
        class Raw(ScrambledMonodromy):
            def _exponent_accuracy(self, exponents, info):
                return 0.0

        raw = plant.floquet(Raw)
        assert not raw.info["canonical_clusters"]
        assert np.min(_blade_phase_purity(raw.vectors, N_BLADES)) < 0.9
        canonical = plant.floquet(ScrambledMonodromy)
        np.testing.assert_allclose(_blade_phase_purity(canonical.vectors, N_BLADES), 1.0,
                                   atol=1e-9)


def test_blade_relabelling_is_the_coleman_transform_of_the_blade_permutation():
    rotating = flap_rotor()
    fixed = rotating.with_frame("fixed")
    S_rot = blade_relabelling(rotating.state_roles)
    S_fix = blade_relabelling(fixed.state_roles)
    assert S_rot.n_blades == S_fix.n_blades == N_BLADES
    x = np.arange(1.0, 2 * N_BLADES + 1)
    # (S x)_b = x_{b+1}: the deflections and the rates of the blades, one place on.
    expected = np.concatenate([np.roll(x[:N_BLADES], -1), np.roll(x[N_BLADES:], -1)])
    np.testing.assert_array_equal(S_rot.operator @ x, expected)
    # Fixed frame: z' = T1^-1 P T1 z, at any azimuth (here 0.7 rad).
    P = np.roll(np.eye(N_BLADES), -1, axis=0)
    T1, _, _ = mbc_matrices(N_BLADES, 0.7)
    block = np.linalg.solve(T1, P @ T1)
    n = N_BLADES
    np.testing.assert_allclose(S_fix.operator[:n, :n], block, atol=1e-14)
    np.testing.assert_allclose(S_fix.operator[n:, n:], block, atol=1e-14)
    assert np.all(S_fix.operator[:n, n:] == 0)
    np.testing.assert_allclose(np.linalg.matrix_power(S_fix.operator, n), np.eye(2 * n),
                               atol=1e-14)
    assert blade_relabelling((StateRole("other", "x"),)) is None
    assert blade_relabelling(rotating.state_roles[1:]) is None  # blade 0 missing


def test_canonical_basis_of_one_exponent_is_the_blade_fourier_basis():
    # Flap and lag on four blades, all eight modes at one exponent: the canonical basis
    # has one phase index per vector, v_b ~ exp(j 2 pi b m / N) (the DFT over blades),
    # and since each m holds a flap and a lag mode, vectors that are already pure are
    # kept (not mixed into flap + lag).
    from symrotor.periodic.modes import canonical_basis

    n = N_BLADES
    roles = tuple(StateRole("blade", q, 1).on_blade(b) for q in ("flap", "lag")
                  for b in range(n))
    dft = np.exp(2j * np.pi * np.outer(np.arange(n), np.arange(n)) / n) / np.sqrt(n)
    pure = np.zeros((2 * n, 2 * n), complex)
    pure[:n, :n], pure[n:, n:] = dft, dft
    rng = np.random.default_rng(1)
    phases = np.exp(2j * np.pi * rng.random(2 * n))
    exponents = np.full(2 * n, -1.0 + 2.0j) + 1e-15 * rng.random(2 * n)
    kept = canonical_basis(exponents, pure * phases, roles, omega=OMEGA, tolerance=1e-9)
    assert kept.clusters == (tuple(range(2 * n)),)
    overlap = np.abs(pure.conj().T @ kept.vectors)  # |<pure_i, new_j>|
    np.testing.assert_allclose(np.sort(overlap, axis=0)[-1], 1.0, atol=1e-12)
    # A flap-lag mix of the same eigenspace: each new vector has one phase index.
    U = rng.normal(size=(2 * n, 2 * n)) + 1j * rng.normal(size=(2 * n, 2 * n))
    mixed = pure @ U
    new = canonical_basis(exponents, mixed / np.linalg.norm(mixed, axis=0), roles,
                          omega=OMEGA, tolerance=1e-9).vectors
    for v in new.T:
        spectrum = np.abs(np.fft.fft(v[:n])) ** 2 + np.abs(np.fft.fft(v[n:])) ** 2
        assert np.max(spectrum) == pytest.approx(np.sum(spectrum), rel=1e-12)


def test_a_repeated_exponent_without_the_symmetry_keeps_the_solvers_basis():
    # Four uncoupled blade oscillators, blades 0 and 1 alike, blades 2 and 3 not: the
    # double exponent's eigenspace (blades 0 and 1) is not mapped onto itself by the
    # relabelling, so there is no canonical basis: the result is the one without roles.
    freqs = (50.0, 50.0, 61.0, 73.0)
    n = len(freqs)
    A = np.zeros((2 * n, 2 * n))
    for b, w in enumerate(freqs):
        A[b, n + b] = 1.0
        A[n + b, b], A[n + b, n + b] = -w**2, -0.1 * w
    roles = tuple(StateRole("blade", "flap", 1, rate=r).on_blade(b)
                  for r in (False, True) for b in range(n))
    with_roles = PeriodicSystem.from_coefficients(A, period=2 * np.pi / OMEGA,
                                                  state_roles=roles).floquet()
    without = PeriodicSystem.from_coefficients(A, period=2 * np.pi / OMEGA).floquet()
    assert with_roles.info["canonical_clusters"] == []
    np.testing.assert_array_equal(with_roles.vectors, without.vectors)
    np.testing.assert_array_equal(with_roles.unfolded_exponents, without.unfolded_exponents)


# ------------------------------------------------------------------- roles and names


def test_multiblade_transform_rewrites_the_blade_roles_and_back():
    model = flap_rotor()
    fixed = model.with_frame("fixed")
    got = {name: (r.multiblade, r.harmonic, r.rate)
           for name, r in zip(fixed.state_names, fixed.state_roles, strict=True)}
    assert got == {"flap1_0": ("0", 0, False), "flap1_1c": ("c", 1, False),
                   "flap1_1s": ("s", 1, False), "flap1_d": ("d", 2, False),
                   "flap1_0_dot": ("0", 0, True), "flap1_1c_dot": ("c", 1, True),
                   "flap1_1s_dot": ("s", 1, True), "flap1_d_dot": ("d", 2, True)}
    assert fixed.with_frame("rotating").state_roles == model.state_roles


def test_state_roles_are_checked():
    with pytest.raises(ValueError, match="StateRole.kind"):
        StateRole("rotor")
    with pytest.raises(ValueError, match="fuselage"):
        StateRole("fuselage", "speed")
    model = flap_rotor()
    with pytest.raises(ValueError, match="state_roles"):
        model.replace(state_roles=model.state_roles[:3])
    with pytest.raises(ValueError, match="state_roles"):
        PeriodicSystem.from_coefficients(np.eye(2), period=1.0,
                                         state_roles=(StateRole("other", "x"),))


FUSELAGE = tuple(StateRole("fuselage", q) for q in ("u", "v", "w", "p", "q", "r", "phi",
                                                       "theta"))


@pytest.mark.parametrize("shares, exponent, name", [
    ({"u": 0.5, "theta": 0.5}, -0.01 + 0.2j, "phugoid"),
    ({"w": 0.5, "q": 0.5}, -2.0 + 3.0j, "short period"),
    ({"v": 0.4, "r": 0.4, "p": 0.2}, -0.5 + 2.8j, "Dutch roll"),
    ({"p": 0.9, "phi": 0.1}, -8.0 + 0j, "roll subsidence"),
    ({"phi": 0.9, "r": 0.1}, -0.02 + 0j, "spiral"),
    ({"w": 0.9, "u": 0.1}, -0.8 + 0j, "heave subsidence"),
    ({"r": 0.9, "v": 0.1}, -0.6 + 0j, "yaw subsidence"),
])
def test_fuselage_modes_are_named_from_their_states(shares, exponent, name):
    participation = np.array([shares.get(r.quantity, 0.0) for r in FUSELAGE])
    n = len(FUSELAGE)
    label = name_mode(FUSELAGE, participation, exponent, np.ones(n), np.zeros(n, int), 0,
                      1.0)
    assert label.name == name and label.kind == "fuselage"


def test_coupled_mode_names_both_groups():
    roles = FUSELAGE + (StateRole("inflow", "nu0"),)
    participation = np.zeros(len(roles))
    participation[3], participation[-1] = 0.55, 0.45  # p and nu0
    label = name_mode(roles, participation, -9.0 + 0j, np.ones(len(roles)),
                      np.zeros(len(roles), int), 0, 1.0)
    assert label.name == "roll subsidence / inflow nu0"


def test_controller_states_of_a_closed_loop_are_named_controller():
    from design.closed_loop import closed_loop

    plant = PeriodicSystem.from_coefficients(
        np.array([[0.0, 1.0], [-4.0, -0.4]]), np.array([[0.0], [1.0]]),
        np.array([[1.0, 0.0]]), period=0.5, state_names=("x", "v"), input_names=("u",),
        output_names=("y",))
    comp = PeriodicSystem.from_coefficients(
        np.array([[-0.05]]), np.array([[1.0]]), np.array([[-0.1]]), period=0.5,
        state_names=("hhc_u",), input_names=("y",), output_names=("u",))
    loop = closed_loop(plant, comp)
    table = loop.floquet().modes()
    controller = [m for m in table if m.kind == "controller"]
    assert [m.name for m in controller] == ["controller hhc_u"]
    assert loop.system.state_roles[-1] == StateRole("controller", "hhc_u")


# ------------------------------------------------------------------------ tracking


def _crossing_family(p):
    """Two oscillators, w_a = 1 + p on (x0, x1) and w_b = 2 - p on (x2, x3), a weak
    coupling; their frequencies cross at p = 0.5 (periodic, T = 0.5 s)."""
    wa, wb = 1.0 + p, 2.0 - p
    A0 = np.zeros((4, 4))
    A0[0:2, 0:2] = [[0.0, 1.0], [-wa**2, -0.02 * wa]]
    A0[2:4, 2:4] = [[0.0, 1.0], [-wb**2, -0.10 * wb]]
    A0[1, 2] = A0[3, 0] = 1e-3
    Ac = 0.05 * np.eye(4)[None]  # a small periodic part
    return PeriodicSystem.from_trigonometric(A0, Ac, np.zeros_like(Ac), period=0.5,
                                             state_names=("a", "a_dot", "b", "b_dot"))


def test_tracking_keeps_two_crossing_modes_apart():
    params = np.linspace(0.0, 1.0, 11)
    tables = [_crossing_family(p).floquet().modes() for p in params]
    tracks = track_modes(tables)
    assert len(tracks.tracks) == 2 and all(None not in tr.rows for tr in tracks.tracks)
    for track in tracks.tracks:
        first = tables[0][track.rows[0]]
        on_a = "a" in dict(first.dominant_states)
        for p, table, row in zip(params, tables, track.rows, strict=True):
            mode = table[row]
            # Identity: the same states carry the mode on either side of the crossing.
            assert ("a" in dict(mode.dominant_states)) == on_a
            expected = (1.0 + p) if on_a else (2.0 - p)
            assert mode.imag == pytest.approx(expected, rel=5e-3)  # coupling shifts
    # Sorting by frequency instead would have swapped them after p = 0.5.
    low = [min(t, key=lambda m: m.imag) for t in tables]
    assert "a" in dict(low[0].dominant_states) and "b" in dict(low[-1].dominant_states)


def test_tracking_skips_missing_tables_and_needs_a_mac():
    tables = [_crossing_family(p).floquet().modes() for p in (0.1, 0.2)]
    tracks = track_modes([tables[0], None, tables[1]])
    assert all(tr.rows[1] is None and None not in (tr.rows[0], tr.rows[2])
               for tr in tracks.tracks)
    assert tracks.values(tracks.tracks[0], "frequency_per_rev") == [None, None, None]
    assert mac([1, 1j], [1, 1j]) == pytest.approx(1.0)
    assert mac([1, 1j], [1, -1j]) == pytest.approx(0.0)  # opposite whirl: orthogonal
    with pytest.raises(ValueError, match="min_mac"):
        track_modes(tables, min_mac=0.0)


def test_floquet_result_with_modes_saves_and_loads(tmp_path):
    fl = linear_rotor("fixed").floquet()
    from symrotor.periodic import FloquetResult

    back = FloquetResult.load(fl.save(tmp_path / "fl.npz"))
    assert back.modes().names == fl.modes().names
    np.testing.assert_array_equal(back.unfolded_exponents, fl.unfolded_exponents)
    table = fl.modes()
    assert ModeTable.load(table.save(tmp_path / "t.npz")).records() == table.records()
    fig = table.plot()
    assert fig.axes[0].get_xlabel().startswith("real part")


class EagerMonodromy(MonodromySolver):
    """The monodromy method with its periodic eigenvectors' harmonics computed inside
    _solve(): FloquetSolver._result's eager path, against which the deferred one (the
    default) is compared."""

    def _solve(self):
        *head, periodic = super()._solve()
        return (*head, PeriodicVectors(periodic.harmonics, periodic.orders, periodic.base))


MODAL_FIELDS = ("unfolded_exponents", "principal_vectors", "harmonic_shifts",
                "state_harmonics", "state_vectors")


@pytest.mark.parametrize("frame", ["rotating", "fixed"])
def test_deferred_modal_data_equal_the_eager_ones(frame, tmp_path):
    # Both paths run the same operations on the same inputs (the canonical basis of the
    # vectors does not depend on the harmonics): the fields agree exactly, whether read
    # directly, after a pickle round trip (which computes them first) or after save/load.
    plant = linear_rotor(frame, mu=0.2, kappa=HUB)
    eager = plant.floquet(EagerMonodromy)
    assert eager.unfolded_exponents is not None
    lazy, pickled, saved = plant.floquet(), plant.floquet(), plant.floquet()
    pickled = pickle.loads(pickle.dumps(pickled))
    saved = type(saved).load(saved.save(tmp_path / "floquet"))
    for result in (lazy, pickled, saved):
        np.testing.assert_array_equal(result.exponents, eager.exponents)
        np.testing.assert_array_equal(result.vectors, eager.vectors)
        for name in MODAL_FIELDS:
            np.testing.assert_array_equal(getattr(result, name), getattr(eager, name))
    assert lazy.modes().names == eager.modes().names
