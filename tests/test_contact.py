"""Roll contact of the belt on pulleys (paper section 5, eqs 40-49), at the level of one term.

What is checked, and against what:

* the consistent tangent of ``RollContact`` (dR/dq, dR/dq_t and the couplings with the free
  pulley's rotation) against central differences of the residual, on a perturbed belt-drive
  state with the transport speed, the driver's shift rate and the pulley's rotation all
  non-zero, on the natural branches and on branches frozen at random (every one of off /
  stick / slip forwards / slip backwards on both pulleys), for each friction law the package
  offers (eq 49 along t_roll from the tangential slip rate; eq 49 as written, from the whole
  relative velocity);
* gap, normal force, pressure, contact energy, creep and Coulomb friction, torque and force on
  the pulley and the powers against hand calculations for a single contact point;
* the torque and force the belt exerts on a pulley against the virtual work of the belt's
  generalised contact forces in a rigid rotation / translation (an identity that holds only
  if the forces act at the surface points p_c, eq 40);
* the candidate search: pulleys far away change nothing, nearby ones count (and a known
  miss: a large pulley behind two small ones, strict xfail).
"""
import inspect
from pathlib import Path

import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.contact import RollContact
from skfem_belt.pulleys import Pulley, Pulleys
from skfem_belt.solvers.newton import newton

from helpers import (assert_contact_tangent, contact_part, contact_term, frozen_branches,
                     pair_count)

ROOT = Path(__file__).resolve().parents[1]
# friction laws the package offers: eq 49 along t_roll from the tangential slip rate, and (if
# RollContact takes ``friction``) eq 49 as written, from the whole relative velocity
LAWS = (["tangential", "vector"] if "friction" in inspect.signature(RollContact).parameters
        else [None])
try:
    import tomllib
except ModuleNotFoundError:                                    # Python 3.10
    import tomli as tomllib


def paper_scene(kind):
    """The paper's belt drive (examples/paper_belt_drive_<kind>.toml) as a dict."""
    data = tomllib.loads((ROOT / "examples" / f"paper_belt_drive_{kind}.toml").read_text())
    data["mesh"] = {"file": str(ROOT / "meshes" / ("paper_ale_40.vtu" if kind == "ale"
                                                   else "paper_standard_60.vtu"))}
    data["analysis"] = {"kind": "static"}
    return data


def moving_scene(kind, law=None):
    """The paper's drive with the shift and the spin-up stretched over 0-20 s."""
    data = paper_scene(kind)
    if law is not None:
        data["contact"]["friction"] = law
    if kind == "standard":
        data["mesh"] = {"elements": 30}
    data["pulley"][0]["shift_times"] = [0.0, 20.0]
    data["pulley"][0]["omega"] = {"times": [0.0, 20.0], "values": [0.0, 12.0]}
    return data


def moving_state(kind, seed=0, law=None):
    """A perturbed belt-drive state (free q, v, a, t) with everything in motion.

    The driver's shift is stretched over 0-20 s and its spin-up too, so that at t = 10 s the
    centre moves slowly (m_t = 0.125 mm/s: its tangential part varies around the wrap, and
    must stay within the stick band), the driver turns at 6 rad/s and (transport element)
    v0 = 0.63 m/s.  The configuration is the static one at half the shift (the driver's
    centre at t; N ~ 15 N, gaps ~ 20 um, stick band |s| < mu |g| c_c / c_cT ~ 2e-4 m/s),
    perturbed by 5 um in positions and slopes (a few points lift off).  The belt slides along
    itself at the driver's surface speed (the standard element: r_t = c r' with c = v0 of
    the transport element) give or take a smooth +-5e-4 m/s, so that points stick and slip
    both ways, plus 5e-5 m/s of noise; the driven pulley turns at rolling speed.
    """
    model = sb.build_model(sb.Scene.from_dict(moving_scene(kind, law)))
    problem = model.steady(sb.Conditions(load=0.5, speed=0.0))
    equations, branches = problem.equations, problem.branches
    static = newton(equations, model.initial(), sb.NewtonSettings(), model.dof_scale,
                    model.force_scale, branches=branches)
    assert static.converged
    rng = np.random.default_rng(seed)
    t = 10.0
    q = static.x + 5e-6 * rng.standard_normal(model.n)
    mesh = model.mesh
    _, d1, d2 = mesh.evaluate(model.expand(q)[:model.n_belt], mesh.x, 2)
    strain = np.mean(np.hypot(d1[0], d1[1])) - 1.0
    # rolling without slip at the inner surface: (v0 + c)(1 + eps) R / r_b = R omega_driver
    surface = 0.10495 * 6.0 / (1.0 + strain)
    c = surface - (model.speed(t)[0] if kind == "ale" else 0.0)
    c = c + 5e-4 * np.sin(2 * np.pi * 7 * mesh.x / mesh.length + rng.uniform(0, 2 * np.pi))
    v_full = np.zeros(model.n_full)
    for row, field in enumerate((d1[0], d1[1], d2[0], d2[1])):
        v_full[mesh.nodal_dofs[row]] = c * field
    v = v_full[model.free] + 5e-5 * rng.standard_normal(model.n)
    q[model.cyclic], v[model.cyclic] = 0.3, 6.0
    a = 1e-2 * rng.standard_normal(model.n)
    return model, q, v, a, t


def is_vector(contact):
    return contact.law.name == "vector"


def point_gaps(model, q_full, t):
    """Gaps (eq 41) of every (point, pulley) pair, computed here from the mesh: contact points
    at s = 1/4, 3/4 of every element on the surface side facing the pulley, flattened as the
    branches are (point-major)."""
    contact = contact_term(model)
    mesh = model.mesh
    x = (mesh.element_start[:, None] + mesh.element_length[:, None]
         * np.array(RollContact.POINTS)).ravel()
    r, a = mesh.evaluate(q_full[:model.n_belt], x, 1)
    n = np.array([-a[1], a[0]]) / np.hypot(a[0], a[1])
    state = contact.pulleys.state(q_full, np.zeros(model.n_full), t)
    gaps = []
    for m, radius in zip(state.center, state.radius):
        side = np.sign(np.einsum("cp,cp->p", n, m[:, None] - r))
        p = r + 0.5 * model.section.thickness * side * n
        gaps.append(np.hypot(p[0] - m[0], p[1] - m[1]) - radius)
    return np.column_stack(gaps).ravel()


def random_branches(model, q, t, rng):
    """Every (point, pulley) pair within 0.2 mm of contact frozen on a random branch (and, for
    the vector law, a random held slip direction)."""
    contact = contact_term(model)
    gap = point_gaps(model, model.expand(q), t)
    assert gap.size == pair_count(contact)
    near = np.flatnonzero(gap < 2e-4)
    codes = np.zeros(gap.size, dtype=np.int8)
    P = contact.n_pulleys
    for k in range(P):                      # every branch on every pulley, in random order
        pairs = near[near % P == k]
        codes[pairs] = rng.permutation(np.arange(pairs.size) % 4)
    angle = rng.uniform(0.0, 2.0 * np.pi, gap.size)
    directions = np.column_stack((np.cos(angle), np.sin(angle)))
    return frozen_branches(contact, codes, directions), codes, near


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("kind", ["ale", "standard"])
def test_contact_jacobian_by_central_differences(kind, law):
    """dR/dq and dR/dq_t of the contact (all blocks, pulley couplings included) on frozen
    branches match central differences of the contact residual.

    Steps: positions and slopes by h = 1e-7 (m, -).  Within a branch the law is smooth with
    geometric length scales >= H/2 = 5 mm (the offset to the surface), so the truncation error
    is ~ (h / 5 mm)^2 ~ 4e-10 of the entries; round-off is ~ 1e-16 |R| / h with |R| < 1e3 N,
    1e-6 N/m against entries up to 5e5 N/m.  On frozen branches the law is linear in the
    velocities (stick: F_T linear in v_c, v_c linear in q_t; slip: mu |F_N| along t_roll or
    a held direction, independent of them), so the velocity step h = 1e-4 m/s only meets
    round-off.  Tolerance 1e-7 of the largest entry of each block (measured 1.8-2.3e-10 for
    dR/dq, 3e-13-1.2e-12 for dR/dq_t, both laws, both elements); a wrong term in the
    tangent is O(1) of its entries, and the pulley row and column are checked against their
    own scale.
    """
    model, q, v, a, t = moving_state(kind, law=law)
    rng = np.random.default_rng(1)
    natural = model.branches(q, v, a, t)
    frozen, codes, near = random_branches(model, q, t, rng)
    contact = contact_term(model)
    P = contact.n_pulleys
    for pulley in range(P):
        counts = np.bincount(codes[near][near % P == pulley], minlength=4)
        assert np.all(counts >= 2), f"every branch on pulley {pulley}: {counts}"
    assert np.count_nonzero(natural[:pair_count(contact)]) > 20
    for active in (natural, frozen):
        assert_contact_tangent(model, q, v, a, t, active, (1e-7, 1e-4),
                               omega_column=active is frozen)


@pytest.mark.parametrize("law", LAWS)
def test_frozen_natural_branches_reproduce_the_law(law):
    """Evaluated on the branches the law itself picks, the frozen residual is the law's, and
    the pairs in contact are those with a negative gap."""
    model, q, v, a, t = moving_state("ale", law=law)
    contact = contact_term(model)
    natural = model.branches(q, v, a, t)
    codes = natural[:pair_count(contact)].astype(int)
    counts = np.bincount(codes, minlength=4)
    assert counts[RollContact.STICK] > 0 and counts[RollContact.SLIP_FORWARD] > 0, counts
    if not is_vector(contact):                      # slip both ways along t_roll
        assert counts[RollContact.SLIP_BACKWARD] > 0, counts
    # contact is on exactly where the gap computed here from the mesh (eq 41) is negative
    gap = point_gaps(model, model.expand(q), t)
    assert np.array_equal(codes != RollContact.OFF, gap < 0.0)
    free = model.evaluate(q, v, a, t, jacobian=False)[0]
    frozen = model.evaluate(q, v, a, t, jacobian=False, active=natural)[0]
    assert np.allclose(free, frozen, rtol=0.0, atol=1e-12 * np.abs(free).max())


# ---- one contact point by hand -------------------------------------------------------------

W, H = 0.08, 0.01
C_C, C_CT, MU = 1.0e8, 1.0e7, 0.5
RADIUS = 0.05
X_C = 0.375                          # the first contact point of element 1 of two on [0, 1]
AREA = W * 0.5 / 2.0                 # A_c = W L / 2 with L = 0.5


def straight_belt(pulleys, v0=None, law=None):
    """A straight belt on [0, 1] along x (two elements, contact points at x = 0.125, 0.375,
    0.625, 0.875 on its upper surface y = H/2), stress-free, no gravity."""
    mesh = sb.BeltMesh.uniform(1.0, 2)
    drive = Pulleys(pulleys)
    contact = RollContact(drive, C_C, C_CT, MU, **({} if law is None else {"friction": law}))
    transport = None if v0 is None else sb.Transport.constant(v0)
    model = sb.BeltModel(mesh, sb.Section(EA=1e3, EI=1e-2, rhoA=1.0, width=W, thickness=H),
                         mesh.nodal_values(sb.line([0.0, 0.0], [1.0, 0.0])),
                         terms=[drive, contact], transport=transport)
    return model, contact


def pressed_pulley(delta, omega=2.0, shift=(0.0, 0.0), name="p"):
    """A driven pulley above the point x = X_C, its surface delta below the belt's top."""
    center = (X_C - 0.5 * shift[0], H / 2 + RADIUS - delta - 0.5 * shift[1])
    return Pulley(name, center, RADIUS, omega=sb.PiecewiseLinear.constant(omega),
                  shift=shift, shift_times=(0.0, 1.0))


def translating(model, vx):
    """Free velocity vector of a rigid translation of the belt along x at vx."""
    v = np.zeros(model.n)
    v[model.pattern.reduced[model.mesh.nodal_dofs[0]]] = vx
    return v


def resultant(model, R):
    """(sum of the x residuals, sum of the y residuals) over the nodal positions: minus the
    resultant of the forces on the belt (Hermite position shape functions sum to one)."""
    rx, ry = (model.pattern.reduced[model.mesh.nodal_dofs[k]] for k in (0, 1))
    return np.array([R[rx].sum(), R[ry].sum()])


def test_single_point_gap_normal_force_pressure_and_energy():
    """A straight belt pressed by delta = 20 um into one pulley at x = 0.375 (the other
    points are >= 0.25 m away): g = -delta, F_N = c_c A_c delta = 1e8 * 0.02 * 2e-5 = 40 N
    along n_roll = -e_y on the belt, pressure c_c delta = 2 kPa, energy c_c A_c g^2 / 2 =
    4e-4 J.  At rest (no slip) there is no friction and no torque."""
    delta = 2e-5
    model, contact = straight_belt([pressed_pulley(delta, omega=0.0)])
    q = model.initial()
    R, _ = model.evaluate(q, None, None, 1.0)            # elastic forces vanish: stress-free
    F_N = C_C * AREA * delta
    assert F_N == pytest.approx(40.0, rel=1e-12)
    assert resultant(model, R) == pytest.approx([0.0, F_N], rel=1e-10, abs=1e-10)
    q_full, v_full = model.expand(q), model.expand_rate(np.zeros(model.n))
    report = contact.report(model, q_full, v_full, 1.0, 0.0)
    assert report["active"] == 1 and report["slipping"] == 0
    assert report["force"][0] == pytest.approx([0.0, F_N], rel=1e-10, abs=1e-10)
    assert report["torque"][0] == pytest.approx(0.0, abs=1e-12)
    pressure = model.term_fields(q_full, np.array([X_C, X_C + 0.01]))["contact_pressure"]
    assert pressure[0] == pytest.approx(C_C * delta, rel=1e-10)
    assert pressure[1] == 0.0                           # (x - X_C)^2 / 2R = 1 mm > delta
    energies = model.energies(q_full, v_full, 1.0)
    assert energies["contact"] == pytest.approx(0.5 * C_C * AREA * delta**2, rel=1e-10)
    # the point lifted off: nothing
    model, contact = straight_belt([pressed_pulley(-1e-6, omega=0.0)])
    R, _ = model.evaluate(model.initial(), None, None, 1.0)
    assert np.abs(R).max() < 1e-12


def expected_friction(relative, F_N, law):
    """Friction on the belt at the single point (eq 49) for the relative velocity
    v_roll - v_c = ``relative`` (t_roll = +e_x there): creep c_cT A_c up to mu |F_N|; the
    tangential law uses the x component only, the vector law the whole vector."""
    w = np.array([relative[0], 0.0]) if law != "vector" else np.asarray(relative, float)
    speed = np.linalg.norm(w)
    creep = C_CT * AREA * w
    if C_CT * AREA * speed <= MU * F_N:
        return creep, w, False
    return MU * F_N * w / speed, w, True


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("v0, shift", [(None, (0.0, 0.0)), (0.3, (0.0, 0.0)),
                                       (None, (0.1, 0.0)), (None, (0.1, 5e-5))],
                         ids=["standard", "transport", "moving-centre", "centre-moving-in"])
def test_single_point_friction_is_creep_bounded_by_coulomb(v0, shift, law):
    """Tangential law at the single point for a sweep of belt speeds.

    The pulley turns at omega = 2 rad/s (surface speed R omega = 0.1 m/s along t_roll = +e_x
    at its lowest point); the belt translates at vx, with transport speed v0 its material
    moves at vx + v0 (eq 48 for a straight belt), and a shifting centre adds its velocity m_t
    (eq 47): v_roll - v_c = (m_t,x + R omega - vx - v0, m_t,y).  The tangential slip rate is
    its x component s; friction on the belt is c_cT A_c s (stick) up to mu |F_N| =
    0.5 * 40 = 20 N, i.e. |s| <= 1e-4 m/s, and mu |F_N| sign(s) beyond (eq 49 along
    t_roll); the vector law takes the whole relative velocity instead (with the centre
    moving into the belt at 0.05 mm/s its normal part shows).  Torque of the belt on the
    pulley: -(p_c - m) x F = -(R - delta) F_T,x; force on it: -F.  Powers: drive -torque
    omega, shift -force . m_t, friction F_T . (v_roll - v_c) (of the part the law uses).
    """
    delta, omega, t = 2e-5, 2.0, 0.5
    model, contact = straight_belt([pressed_pulley(delta, omega, shift)], v0, law)
    q = model.initial()
    m_t = np.array(shift)                                # shift over 0-1 s
    F_N = C_C * AREA * delta
    rolling = RADIUS * omega + m_t[0] - (v0 or 0.0)
    slipping = []
    for ds in (-3e-4, -1.01e-4, -9.9e-5, -5e-5, -1e-6, 0.0, 2e-5, 9.9e-5, 1.01e-4, 1e-3):
        v = translating(model, rolling - ds)             # tangential slip rate s = ds
        R, _ = model.evaluate(q, v, None, t)
        F_T, w, slip = expected_friction((ds, m_t[1]), F_N, law)
        slipping.append(slip)
        assert np.linalg.norm(F_T) <= MU * F_N * (1 + 1e-12)
        F = F_T + np.array([0.0, -F_N])                  # on the belt
        # the transport terms of a straight stress-free belt add nothing to R
        assert resultant(model, R) == pytest.approx(-F, rel=1e-9, abs=1e-9)
        q_full, v_full = model.expand(q), model.expand_rate(v)
        history = model.term_history(q_full, v_full, t)
        assert history["p.torque"] == pytest.approx(-(RADIUS - delta) * F_T[0], rel=1e-9,
                                                    abs=1e-12)
        assert [history["p.force_x"], history["p.force_y"]] == pytest.approx(
            -F, rel=1e-9, abs=1e-9)
        assert history["slipping_points"] == int(slip)
        assert history["friction_power"] == pytest.approx(F_T @ w, rel=1e-8, abs=1e-15)
        assert history["friction_power"] >= 0.0
        assert history["drive_power"] == pytest.approx(-history["p.torque"] * omega, rel=1e-12)
        assert history["shift_power"] == pytest.approx(F @ m_t, rel=1e-9, abs=1e-12)
    assert any(slipping) and not all(slipping)



def test_friction_law_switches_the_reading_of_eq_49_inside_a_block_only():
    """``RollContact.friction_law``: inside the block the other reading of eq 49 acts (at the
    single point with the centre moving into the belt, the vector law's friction has the
    normal part that the tangential law leaves out); after it, and after an error inside
    it, the contact's own law is back; a name that is no law is refused."""
    delta, omega, t, shift = 2e-5, 2.0, 0.5, (0.1, 5e-5)
    model, contact = straight_belt([pressed_pulley(delta, omega, shift)], None, "vector")
    q = model.initial()
    v = translating(model, RADIUS * omega + shift[0] - 5e-5)
    F_N = C_C * AREA * delta

    def friction():
        return -resultant(model, model.evaluate(q, v, None, t)[0]) - np.array([0.0, -F_N])

    vector = friction()
    with contact.friction_law("tangential"):
        assert friction() == pytest.approx(expected_friction((5e-5, 5e-5), F_N, "tangential")[0],
                                           rel=1e-9, abs=1e-9)
    assert friction() == pytest.approx(vector, rel=1e-12)
    assert vector == pytest.approx(expected_friction((5e-5, 5e-5), F_N, "vector")[0], rel=1e-9)
    with pytest.raises(RuntimeError):
        with contact.friction_law("tangential"):
            raise RuntimeError("inside")
    assert contact.law.name == "vector"
    with pytest.raises(ValueError, match="friction must be"):
        with contact.friction_law("coulomb"):
            pass

def at_point(contact, code, direction=(1.0, 0.0)):
    """Branches: the pair (point 1 = x 0.375, the only pulley) frozen on ``code`` (a slip of
    the vector law held along ``direction``), all others off."""
    codes = np.zeros(pair_count(contact), dtype=np.int8)
    codes[1] = code
    directions = np.zeros((codes.size, 2))
    directions[1] = direction
    return frozen_branches(contact, codes, directions)


@pytest.mark.parametrize("law", LAWS)
def test_stick_and_slip_branches_meet_at_the_coulomb_bound(law):
    """At c_cT A_c |s| = mu |F_N| the stick and slip branches give the same force (the law
    is continuous); frozen on a branch past it, each branch is its own formula extended:
    stick c_cT A_c s = 2 mu F_N at s = 2 x bound, slip mu F_N along t_roll (tangential:
    forwards or backwards; vector law: along the held direction)."""
    delta, omega = 2e-5, 2.0
    model, contact = straight_belt([pressed_pulley(delta, omega)], law=law)
    q = model.initial()
    F_N = C_C * AREA * delta
    bound = MU * F_N / (C_CT * AREA)                     # 1e-4 m/s
    for s, code in ((bound, RollContact.SLIP_FORWARD), (-bound, RollContact.SLIP_BACKWARD)):
        v = translating(model, RADIUS * omega - s)
        direction = (np.sign(s), 0.0)
        results = [model.evaluate(q, v, None, 1.0, jacobian=False,
                                  active=at_point(contact, branch, direction))[0]
                   for branch in (RollContact.STICK, code)]
        assert np.allclose(results[0], results[1], rtol=0, atol=1e-9 * F_N)
        assert resultant(model, results[0])[0] == pytest.approx(-np.sign(s) * MU * F_N,
                                                                rel=1e-9)
    v = translating(model, RADIUS * omega - 2 * bound)
    for code, direction, expected in ((RollContact.STICK, (1.0, 0.0), 2 * MU * F_N),
                                      (RollContact.SLIP_FORWARD, (1.0, 0.0), MU * F_N),
                                      (RollContact.SLIP_BACKWARD, (-1.0, 0.0), -MU * F_N)):
        R = model.evaluate(q, v, None, 1.0, jacobian=False,
                           active=at_point(contact, code, direction))[0]
        assert resultant(model, R)[0] == pytest.approx(-expected, rel=1e-9)


def test_single_point_force_acts_at_the_surface_point():
    """The generalised contact forces do the virtual work of F at p_c = r + (H/2) n: in a
    rigid rotation about the origin the belt's residual works -p_c x F, and p_c sits H/2
    above the centreline (the lever H/2 = 5 mm of the friction force F_T = 10 N shows)."""
    delta = 2e-5
    model, contact = straight_belt([pressed_pulley(delta, 2.0)])
    q = model.initial()
    F_N = C_C * AREA * delta
    F_T = 0.5 * MU * F_N
    v = translating(model, RADIUS * 2.0 - F_T / (C_CT * AREA))
    R, _ = model.evaluate(q, v, None, 1.0)
    rotation = rigid_rotation(model, model.expand(q), np.zeros(2))
    p_c = np.array([X_C, H / 2])
    F = np.array([F_T, -F_N])
    assert R @ rotation == pytest.approx(-(p_c[0] * F[1] - p_c[1] * F[0]), rel=1e-10)


# ---- the belt-drive state: torque and force on the pulleys ---------------------------------

def rigid_rotation(model, q_full, center):
    """Free vector of the belt's infinitesimal rigid rotation about ``center`` (pulley DOFs
    zero): positions move by perp(r - m), slopes by perp(r')."""
    mesh = model.mesh
    full = np.zeros(model.n_full)
    r = q_full[mesh.nodal_dofs[:2]] - np.asarray(center)[:, None]
    a = q_full[mesh.nodal_dofs[2:]]
    full[mesh.nodal_dofs[0]], full[mesh.nodal_dofs[1]] = -r[1], r[0]
    full[mesh.nodal_dofs[2]], full[mesh.nodal_dofs[3]] = -a[1], a[0]
    return full[model.free]


def test_torque_and_force_on_pulleys_by_virtual_rigid_motions():
    """With only the pairs of pulley k active, the belt's contact residual R_k does, in a
    rigid rotation of the belt about the pulley centre m_k, the work
    R_k . dq = -sum F . dp_c = -sum (p_c - m) x F = torque of the belt on pulley k, and in
    a translation e the work -sum F . e = force on pulley k . e.  The free pulley's own
    residual is +sum (p_c - m) x F = -torque (its equation I omega_t = torque - load).
    Identities of linear algebra once p_c and dp_c/dq are right: round-off only (1e-9)."""
    model, q, v, a, t = moving_state("ale")
    contact = contact_term(model)
    P = contact.n_pulleys
    natural = model.branches(q, v, a, t)
    q_full, v_full = model.expand(q), model.expand_rate(v)
    history = model.term_history(q_full, v_full, t)
    state = contact.pulleys.state(q_full, v_full, t)
    belt = model.free < model.n_belt
    for k, pulley in enumerate(contact.pulleys.pulleys):
        only = np.where(np.arange(natural.size) % P == k, natural, 0)
        assert np.count_nonzero(only) > 10
        R = contact_part(model, q, v, a, t, only)
        torque = history[f"{pulley.name}.torque"]
        force = np.array([history[f"{pulley.name}.force_x"], history[f"{pulley.name}.force_y"]])
        assert abs(torque) > 0.05 and np.linalg.norm(force) > 10.0
        rotation = rigid_rotation(model, q_full, state.center[k])
        assert R[belt] @ rotation[belt] == pytest.approx(torque, rel=1e-9)
        for e in range(2):
            shift = np.zeros(model.n)
            shift[model.pattern.reduced[model.mesh.nodal_dofs[e]]] = 1.0
            assert R @ shift == pytest.approx(force[e], rel=1e-9)
        if not pulley.driven:
            assert R[model.cyclic][0] == pytest.approx(-torque, rel=1e-12)


# ---- candidate search ----------------------------------------------------------------------

def test_candidates_are_the_pairs_within_the_margin_and_kept_while_nothing_moved_far():
    """The candidate pairs are every (point, pulley) pair whose centreline point lies within
    R + 1.5 margin of the centre (computed here from the mesh); the list is kept for a
    belt moved by 1 % of the margin and made again, for the moved belt, after 30 %."""
    model, q, v, a, t = moving_state("ale")
    contact = contact_term(model)
    mesh = model.mesh
    x = (mesh.element_start[:, None] + mesh.element_length[:, None]
         * np.array(RollContact.POINTS)).ravel()

    def by_distance(q_full):
        r, = mesh.evaluate(q_full[:model.n_belt], x, 0)
        state = contact.pulleys.state(q_full, np.zeros(model.n_full), t)
        distance = np.hypot(r[0][:, None] - state.center[:, 0], r[1][:, None] - state.center[:, 1])
        return np.nonzero(distance - state.radius <= 1.5 * contact.margin), state

    q_full = model.expand(q)
    expected, state = by_distance(q_full)
    found = contact._candidates(q_full, state)
    assert 0 < found[0].size < len(x) * contact.n_pulleys
    assert all(np.array_equal(f, e) for f, e in zip(found, expected))
    branches, directions = found[2:]                 # of a live evaluation: the law's own
    assert np.all(branches == -1) and branches.shape == found[0].shape
    assert directions.shape == (found[0].size, 2) and not directions.any()
    for fraction, kept in ((0.01, True), (0.3, False)):
        moved = q_full.copy()
        moved[mesh.nodal_dofs[1]] += fraction * contact.margin        # the belt up, rigidly
        expected, state = by_distance(moved)
        again = contact._candidates(moved, state)
        assert (again[0] is found[0]) == kept
        if not kept:
            assert all(np.array_equal(f, e) for f, e in zip(again, expected))
            assert not np.array_equal(again[0], found[0])


def test_far_away_pulleys_change_nothing():
    """The paper's drive with 40 more (driven, so DOF-free) pulleys 2-10 m away, not in the
    belt's path: residual, Jacobian, branches and the two pulleys' torques are the same to
    round-off, and the far pulleys see no force."""
    model, q, v, a, t = moving_state("ale")
    data = moving_scene("ale")
    rng = np.random.default_rng(3)
    far = []
    while len(far) < 40:
        angle, distance = rng.uniform(0, 2 * np.pi), rng.uniform(2.0, 10.0)
        pulley = {"name": f"far{len(far)}", "radius": float(rng.uniform(0.05, 0.5)),
                  "center": [distance * np.cos(angle), distance * np.sin(angle)],
                  "omega": float(rng.uniform(-10, 10))}
        # rigid pulleys may not overlap (the scene refuses it): draw again where they would
        if all(np.hypot(*np.subtract(pulley["center"], p["center"])) >= pulley["radius"]
               + p["radius"] for p in far):
            far.append(pulley)
    data["pulley"] += far
    data["path"]["pulleys"] = ["driver", "driven"]
    crowded = sb.build_model(sb.Scene.from_dict(data))
    assert crowded.n == model.n
    R0, J0 = model.evaluate(q, v, a, t)
    R1, J1 = crowded.evaluate(q, v, a, t)
    assert np.allclose(R1, R0, rtol=0, atol=1e-12 * np.abs(R0).max())
    assert np.allclose(J1.toarray(), J0.toarray(), rtol=0, atol=1e-12 * abs(J0).max())
    b0, b1 = model.branches(q, v, a, t), crowded.branches(q, v, a, t)
    P0, P1 = contact_term(model).n_pulleys, contact_term(crowded).n_pulleys
    assert np.array_equal(b1.reshape(-1, P1)[:, :P0], b0.reshape(-1, P0))
    assert not np.any(b1.reshape(-1, P1)[:, P0:])
    h0 = model.term_history(model.expand(q), model.expand_rate(v), t)
    h1 = crowded.term_history(crowded.expand(q), crowded.expand_rate(v), t)
    for name in ("driver", "driven"):
        assert h1[f"{name}.torque"] == pytest.approx(h0[f"{name}.torque"], rel=1e-12)
    assert all(h1[f"far{i}.torque"] == 0.0 and h1[f"far{i}.force_x"] == 0.0 for i in range(40))


def test_nearby_pulley_just_outside_and_just_inside():
    """A second pulley next to the pressed one: 1 um clear of the belt it adds nothing, 1 um
    in it adds its own point force c_c A_c 1e-6 = 2 N (at x = 0.625)."""
    delta = 2e-5
    main = pressed_pulley(delta, 0.0)
    for clearance, extra in ((1e-6, 0.0), (-1e-6, C_C * AREA * 1e-6)):
        other = Pulley("q", (0.625, H / 2 + RADIUS + clearance), RADIUS,
                       omega=sb.PiecewiseLinear.constant(0.0))
        model, contact = straight_belt([main, other])
        R, _ = model.evaluate(model.initial(), None, None, 1.0)
        assert resultant(model, R) == pytest.approx([0.0, C_C * AREA * delta + extra],
                                                    rel=1e-10, abs=1e-10)


def test_contact_with_a_large_pulley_next_to_two_small_ones():
    """The point x = 0.375 pressed 20 um into a pulley of radius 1 m (centre 1 m away); two
    idlers of radius 1 cm whose centres are 3.6 cm from the point stand clear of the belt
    (gap 5 mm).  The force on the belt must be c_c A_c delta = 40 N whatever the idlers."""
    delta = 2e-5
    big = Pulley("big", (X_C, H / 2 + 1.0 - delta), 1.0, omega=sb.PiecewiseLinear.constant(0.0))
    idlers = [Pulley(f"idler{i}", (X_C + side * 0.03, H / 2 + 0.02), 0.01,
                     omega=sb.PiecewiseLinear.constant(0.0)) for i, side in enumerate((-1, 1))]
    model, contact = straight_belt([big] + idlers)
    R, _ = model.evaluate(model.initial(), None, None, 1.0)
    assert resultant(model, R)[1] == pytest.approx(C_C * AREA * delta, rel=1e-10)
