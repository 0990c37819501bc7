"""The compiled roll contact (``contact_kernels``) against the numpy reference (``contact_law``).

The reference is eqs 40-49 written out in numpy from the belt's centreline at the contact
points, as ``mesh.evaluate`` gives it (not from the compiled path's shape tables); the
compiled path is the contact term as the model runs it.  On random states with points off,
sticking and slipping (both ways) on three pulleys (inside the belt and outside it, one
shifting, one free), for both readings of eq 49, the two must give the same gaps, branches,
forces, slip rates and speeds, friction powers and torques on the pulleys, to round-off.

Then the compiled tangent: K = dR/dq, C = dR/dq_t and the couplings with the free pulley's
rotation against central differences of the residual, on the law's own branches (there the
vector law's slip is mu |F_N| w / |w| with w varying: the branch that ``test_contact.py``'s
frozen checks do not reach) and on branches frozen at random, for both laws.
"""
import numpy as np
import pytest

import skfem_belt as sb
from skfem_belt.contact import RollContact
from skfem_belt.contact_kernels import (BRANCH, FORCE_X, FORCE_Y, FRICTION, FRICTION_POWER, GAP,
                                        MOMENT, OFF, SLIP_BACKWARD, SLIP_FORWARD, SLIP_RATE,
                                        SLIP_SPEED, SLIP_X, SLIP_Y, STICK)
from skfem_belt.contact_law import contact_law, surface_point
from skfem_belt.pulleys import Pulley, Pulleys

from helpers import (assert_contact_tangent, contact_term, frozen_branches,
                     graded_nodes)

LAWS = ["tangential", "vector"]
W, H = 0.08, 0.01
C_C, C_CT, MU = 1.0e8, 1.0e7, 0.5
V0 = 0.3                                   # transport speed of the belt's material [m/s]
CENTER, R_BELT, SWEEP = np.array([0.1, -0.2]), 0.2, 3.0
T = 0.5


def wrapped_state(law, seed):
    """A belt wrapped on an arc (radius 0.2 m, 3 rad, 12 graded elements) around a driven
    pulley inside it whose centre shifts, a free pulley inside it 0.3 mm off-centre, and a
    driven pulley of radius 0.3 m pressed 0.5 mm into its outside (points facing it have
    y = -H/2).

    Positions are perturbed by 20 um and slopes by 1e-4, so gaps on the inner pulleys are
    within about +-30 um: points on and off.  The belt turns about the centre so that its
    surfaces roll on the driven pulleys, with 3e-4 m/s of noise in every velocity DOF (the
    stick band is mu |g| c_c / c_cT ~ 1e-4 m/s), so points stick and slip both ways, and the
    transport speed is v0 = 0.3 m/s.  Returns model, free q, v, a and t."""
    rng = np.random.default_rng(seed)
    mesh = sb.BeltMesh(graded_nodes(0.0, R_BELT * SWEEP, 12, seed))
    R_in, R_out, omega = R_BELT - H / 2 - 1e-5, 0.3, 2.0
    # the belt's surfaces move at (spin + v0 / R_BELT) times their radius, spin its rigid
    # rotation: rolling on both driven pulleys at this rate
    rate = omega * R_in / (R_BELT - H / 2)
    inner = Pulley("inner", CENTER - (0.0, 1e-4), R_in, omega=sb.PiecewiseLinear.constant(omega),
                   shift=(0.0, 2e-5), shift_times=(0.0, 1.0))
    free = Pulley("free", CENTER + (3e-4, 0.0), R_in, inertia=0.1)
    angle = 1.2
    outer_center = CENTER + (R_BELT + H / 2 + R_out - 5e-4) * np.array([np.cos(angle),
                                                                        np.sin(angle)])
    outer = Pulley("outer", outer_center, R_out,
                   omega=sb.PiecewiseLinear.constant(-rate * (R_BELT + H / 2) / R_out))
    drive = Pulleys([inner, free, outer])
    contact = RollContact(drive, C_C, C_CT, MU, friction=law)
    section = sb.Section(EA=1e3, EI=1e-2, rhoA=1.0, width=W, thickness=H)
    path = sb.arc(CENTER, R_BELT, -0.5 * np.pi, SWEEP)
    model = sb.BeltModel(mesh, section, mesh.nodal_values(path), terms=[drive, contact],
                         transport=sb.Transport.constant(V0))
    q_full = np.zeros(model.n_full)
    q_full[:model.n_belt] = mesh.nodal_values(path)
    q_full[mesh.nodal_dofs[:2]] += 2e-5 * rng.standard_normal((2, mesh.n_nodes))
    q_full[mesh.nodal_dofs[2:]] += 1e-4 * rng.standard_normal((2, mesh.n_nodes))
    spin = rate - V0 / R_BELT
    v_full = np.zeros(model.n_full)
    r = q_full[mesh.nodal_dofs[:2]] - CENTER[:, None]
    slope = q_full[mesh.nodal_dofs[2:]]
    v_full[mesh.nodal_dofs[0]], v_full[mesh.nodal_dofs[1]] = -spin * r[1], spin * r[0]
    v_full[mesh.nodal_dofs[2]], v_full[mesh.nodal_dofs[3]] = -spin * slope[1], spin * slope[0]
    q = q_full[model.free]
    v = v_full[model.free] + 3e-4 * rng.standard_normal(model.n)
    pulley = model.cyclic
    q[pulley], v[pulley] = 0.7, omega * (1.0 + 2e-4 * rng.standard_normal())
    return model, q, v, np.zeros(model.n), T


def reference(model, q, v, t, branch=None, held=None):
    """The numpy law at every (point, pulley) pair, point-major as the branches are."""
    contact = contact_term(model)
    mesh = model.mesh
    q_full, v_full = model.expand(q), model.expand_rate(v)
    x = (mesh.element_start[:, None] + mesh.element_length[:, None]
         * np.array(RollContact.POINTS)).ravel()
    r, r_x, r_xx = (f.T for f in mesh.evaluate(q_full[:model.n_belt], x, 2))
    r_t, r_xt = (f.T for f in mesh.evaluate(v_full[:model.n_belt], x, 1))
    area = np.repeat(0.5 * W * mesh.element_length, len(RollContact.POINTS))
    state = contact.pulleys.state(q_full, v_full, t)
    P = contact.n_pulleys
    point, pulley = np.repeat(np.arange(x.size), P), np.tile(np.arange(P), x.size)
    p_c, v_c = surface_point(r[point], r_x[point], r_xx[point], r_t[point], r_xt[point],
                             state.center[pulley], H / 2, V0)
    return contact_law(p_c, v_c, state.center[pulley], state.center_velocity[pulley],
                       state.radius[pulley], state.omega[pulley], area[point], C_C, C_CT, MU,
                       contact.law.name, branch, held)


def compiled(model, q, v, t, active=None):
    """The contact term's per-pair output: pair indices (point-major) and rows."""
    contact = contact_term(model)
    point, pulley, out, _ = contact._evaluate(model.expand(q), model.expand_rate(v), t, V0,
                                              active=active)
    return point * contact.n_pulleys + pulley, out


def assert_pairs_equal(out, ref, pair, rtol=1e-12):
    """Compiled rows ``out`` of the pairs ``pair`` equal to the reference's to ``rtol`` of
    the scale each quantity is computed at: a gap is a difference of lengths ~ R, a slip
    velocity w one of velocities ~ R omega (compared as w = direction |w|), a force at most
    its largest value, a power F_T . (v_roll - v_c) ~ |F_T| R omega."""
    def close(name, a, b, scale):
        assert np.abs(a - b).max() <= rtol * scale, (name, np.abs(a - b).max(), scale)

    speed = 0.5                                   # > R omega on every pulley [m/s]
    force = np.abs(ref.force[pair]).max()
    close("gap", out[:, GAP], ref.gap[pair], R_BELT)
    close("force", out[:, [FORCE_X, FORCE_Y]], ref.force[pair], force)
    close("friction", out[:, FRICTION], ref.friction[pair], force)
    close("slip rate", out[:, SLIP_RATE], ref.slip_rate[pair], speed)
    close("slip speed", out[:, SLIP_SPEED], ref.slip_speed[pair], speed)
    close("slip velocity", out[:, [SLIP_X, SLIP_Y]] * out[:, [SLIP_SPEED]],
          ref.slip_direction[pair] * ref.slip_speed[pair, None], speed)
    unit = np.hypot(out[:, SLIP_X], out[:, SLIP_Y])
    assert np.allclose(unit[out[:, SLIP_SPEED] > 0.0], 1.0, rtol=0.0, atol=1e-14)
    close("friction power", out[:, FRICTION_POWER], ref.friction_power[pair],
          np.abs(ref.friction[pair]).max() * speed)
    close("torque", -out[:, MOMENT], ref.torque[pair], force * R_BELT)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("seed", [0, 1, 4])
def test_compiled_law_equals_the_reference(law, seed):
    """On the law's own branches: the same pairs in contact (g < 0), the same branches, and
    the same numbers; every branch occurs (off, stick, slip, for the tangential law slip
    both ways) and every pulley is touched."""
    model, q, v, a, t = wrapped_state(law, seed)
    ref = reference(model, q, v, t)
    pair, out = compiled(model, q, v, t)
    assert np.array_equal(np.sort(pair), np.flatnonzero(ref.gap < 0.0))
    assert np.array_equal(out[:, BRANCH], ref.branch[pair])
    assert_pairs_equal(out, ref, pair)
    counts = np.bincount(ref.branch, minlength=4)
    assert counts[OFF] > 0 and counts[STICK] > 0 and counts[SLIP_FORWARD] > 0, counts
    assert law == "vector" or counts[SLIP_BACKWARD] > 0, counts
    P = contact_term(model).n_pulleys
    assert set(pair % P) == set(range(P))


def random_frozen(model, q, v, t, rng):
    """Every pair within 0.2 mm of contact frozen on a random branch, off included, with a
    random held slip direction (pairs past g = 0 that stay frozen in contact pull: each branch
    is extended past its switch); the pairs further away off."""
    contact = contact_term(model)
    near = reference(model, q, v, t).gap < 2e-4
    codes = np.where(near, rng.integers(0, 4, contact.n_pairs), OFF)
    angle = rng.uniform(0.0, 2.0 * np.pi, contact.n_pairs)
    held = np.column_stack((np.cos(angle), np.sin(angle)))
    return codes, held, frozen_branches(contact, codes, held)


@pytest.mark.parametrize("law", LAWS)
def test_compiled_law_equals_the_reference_on_frozen_branches(law):
    """Frozen at random (a slip of the vector law along its held direction, of the tangential
    law forwards or backwards as frozen), lifted-off pairs too: the same forces and the rest.
    The branch by the law is compared where the law has the pair in contact."""
    model, q, v, a, t = wrapped_state(law, 3)
    codes, held, active = random_frozen(model, q, v, t, np.random.default_rng(4))
    ref = reference(model, q, v, t, branch=codes, held=held)
    pair, out = compiled(model, q, v, t, active)
    assert np.array_equal(pair, np.flatnonzero(codes != OFF))
    assert_pairs_equal(out, ref, pair)
    touching = ref.gap[pair] < 0.0
    assert np.count_nonzero(~touching) > 5
    assert np.array_equal(out[touching, BRANCH], ref.branch[pair][touching])


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("branches", ["law", "frozen"])
def test_tangent_by_central_differences(law, branches):
    """K and C of the contact (the free pulley's torque row and omega column included)
    against central differences, step h = 1e-8 in positions, slopes and their rates.

    The step is small because on the law's own branches the vector law's slip force
    mu |F_N| w / |w| turns with w (|w| ~ 1e-4 m/s here): at h = 1e-7 its truncation error is
    8e-7 of the entries; at 1e-8 the error is 1-7e-9 of the largest entry of each block (both
    laws, both kinds of branches; at 1e-9 round-off takes over, 2-6e-8).  No pair may change
    branch within the step (checked).  Tolerance 1e-7 of the largest entry of each block, the
    pulley's row and column against their own scale; a wrong term is O(1) of its entries."""
    model, q, v, a, t = wrapped_state(law, 5)
    active = None
    if branches == "frozen":
        active = random_frozen(model, q, v, t, np.random.default_rng(6))[2]
    h = 1e-8
    base = compiled(model, q, v, t, active)
    for e in np.eye(model.n) * h:             # the branches hold within the step
        for dq, dv in ((e, 0.0), (0.0, e)):
            pair, out = compiled(model, q + dq, v + dv, t, active)
            assert np.array_equal(pair, base[0]) and np.array_equal(out[:, BRANCH],
                                                                    base[1][:, BRANCH])
    assert_contact_tangent(model, q, v, a, t, active, (h, h))
