"""Penalty roll contact with regularised Coulomb friction, paper section 5 (eqs 40-49).

Every element has two contact points, at x_bar = -L/4 and +L/4 (reference s = 1/4, 3/4), on
the belt surface that faces the pulley: p_c = r + y_c n with y_c = +-H/2 (eq 40), the sign
chosen per point and pulley so that the offset points towards the pulley centre m.  With
d = p_c - m, rho = |d|, n_roll = d / rho, t_roll = n_roll^perp:

    gap        g = rho - R                                          (eq 41)
    normal     F_N = -c_c g A_c n_roll  if g < 0, A_c = W L / 2     (eqs 42-44)
    velocities v_c = p_c_t + v0 p_c'  (eq 48),   v_roll = m_t + R omega t_roll  (eq 47)
    slip rate  s = (v_roll - v_c) . t_roll
    friction   F_T = c_cT A_c s t_roll  while |F_T| <= mu |F_N|,
               F_T = mu |F_N| sign(s) t_roll  otherwise                           (eq 49)

F = F_N + F_T acts on the belt at p_c (generalised force F . dp_c/dq); -F acts on the pulley
at the same point, so the belt's torque on the pulley is -(p_c - m) x F.  The pulley centre
velocity m_t enters v_roll because the paper's driving pulley is shifted.

Reading of eq 49: the paper writes the friction force along the vector v_roll - v_c and calls
it tangential; v_roll is tangential (eq 47), and the normal part of v_roll - v_c is the rate
of penetration, which the normal law (eq 43) already answers.  Taking the whole vector would
let a belt that is merely pressed into a pulley (the driver's shift) "slip" in the normal
direction at the full Coulomb bound.  So the law here is eq 49 for the tangential relative
velocity s: stick is creep c_cT A_c s, slip is the Coulomb bound mu |F_N|.

Switches: the law is continuous (F_N -> 0 as g -> 0, the stick and slip branches meet where
c_cT |v_roll - v_c| = mu |F_N|) but its derivative jumps at contact/no-contact and at
stick/slip, and the stick branch is very stiff (c_cT A_c against the inertia of a point),
so a point at a switch can make Newton cycle.  The term therefore names the branch of every
(point, pulley) pair (``branches``: 0 off, 1 stick, 2 / 3 slip forwards / backwards) and
evaluates the law on frozen
branches when asked (``state.active``), each branch extended smoothly past its switch; the
solver re-checks the branches after convergence and solves again if they changed (see
``solvers.newton``), so the converged state satisfies the law as written.  Candidates: only
pulleys whose centre lies within R + H + margin of a point are checked (a k-d tree over
pulley centres, kept while nothing moved more than a quarter of the margin).
"""
import numpy as np
from scipy.spatial import cKDTree

from .element import hermite_shape

_ROT = np.array([[0.0, -1.0], [1.0, 0.0]])        # a^perp = _ROT @ a (eq 4)
_EYE = np.eye(2)


def _perp(a):
    return np.stack((-a[..., 1], a[..., 0]), axis=-1)


def _outer(a, b):
    return a[..., :, None] * b[..., None, :]


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _matvec(A, x):
    return np.einsum("...ij,...j->...i", A, x)


# Operators from the 8 DOFs of an element to a 2-vector at a point are sums of the shape
# functions (and their derivatives) times 2 x 2 matrices: O = sum_a S_a (x) A_a with
# S = (N, N', N'') of shape (points, 3, 4) and A of shape (points, 3, 2, 2).

def _apply_transpose(S, A, F):
    """O^T F for each point: (points, 8)."""
    AtF = (np.swapaxes(A, -1, -2) @ F[:, None, :, None])[..., 0]          # (p, 3, 2)
    return (np.swapaxes(S, 1, 2) @ AtF).reshape(len(F), 8)


def _shape_products(S):
    """S_a[k] S_b[l] for each point, as (points, 16 (k, l), 9 (a, b))."""
    SS = S[:, :, None, :, None] * S[:, None, :, None, :]                  # (p, a, b, k, l)
    return SS.reshape(len(S), 9, 16).transpose(0, 2, 1)


def _assemble_blocks(SS, blocks):
    """sum_ab S_a[k] S_b[l] blocks_ab[c, d] as (points, 8, 8); blocks of shape (p, 3, 3, 2, 2)."""
    p = len(blocks)
    out = SS @ blocks.reshape(p, 9, 4)                                     # (p, (k, l), (c, d))
    return out.reshape(p, 4, 4, 2, 2).transpose(0, 1, 3, 2, 4).reshape(p, 8, 8)


def _gram_blocks(A, B):
    """A_a^T B_b for each point: (points, 3, 3, 2, 2)."""
    return np.swapaxes(A, -1, -2)[:, :, None] @ B[:, None]


class RollContact:
    """Contact between the belt of a model and the pulleys of a ``pulleys.Pulleys`` term."""

    n_dofs = 0
    POINTS = (0.25, 0.75)
    OFF, STICK, SLIP_FORWARD, SLIP_BACKWARD = 0, 1, 2, 3

    def __init__(self, pulleys, c_c, c_cT, mu, margin=None, hysteresis=1e-3):
        if not (c_c > 0 and c_cT >= 0 and mu >= 0 and 0 <= hysteresis < 1):
            raise ValueError("contact needs c_c > 0, c_cT >= 0, mu >= 0, 0 <= hysteresis < 1")
        self.pulleys = pulleys
        self.c_c, self.c_cT, self.mu = float(c_c), float(c_cT), float(mu)
        self.margin = margin
        self.hysteresis = float(hysteresis)
        self.first_dof = None

    # --- term protocol ---------------------------------------------------------------------
    def blocks(self, model):
        mesh = model.mesh
        return [np.vstack((mesh.element_dofs, np.full(mesh.n_elements, dof)))
                for dof in (self.pulleys.dofs() if self.pulleys.n_dofs else [])]

    def setup(self, model):
        mesh, section = model.mesh, model.section
        if not (section.width > 0 and section.thickness > 0):
            raise ValueError("roll contact needs the belt's width and thickness")
        self.half_thickness = 0.5 * section.thickness
        s = np.array(self.POINTS)
        h = mesh.element_length
        shapes = hermite_shape(s[None, :], h[:, None])[:3]                  # 3 x (4, nel, 2)
        self.shapes = np.array(shapes).transpose(2, 3, 0, 1).reshape(-1, 3, 4)  # (points, 3, 4)
        self.element = np.repeat(np.arange(mesh.n_elements), len(s))   # point -> element
        self.x = (mesh.element_start[:, None] + h[:, None] * s).ravel()  # arc length of points
        self.area = np.repeat(0.5 * section.width * h, len(s))         # A_c = W L / 2 (eq 44)
        self.dofs = mesh.element_dofs[:, self.element].T                # (points, 8)
        self.n_belt = model.n_belt
        self.margin = self.margin if self.margin is not None else section.thickness + h.max()
        self._element_positions = model._element_positions
        self.n_pulleys = len(self.pulleys.pulleys)
        self.n_branches = len(self.element) * self.n_pulleys
        self._verlet = None
        self._free_slot = {k: i for i, k in enumerate(self.pulleys.free)}
        if self.pulleys.n_dofs:
            self._coupled_positions = np.stack([model.pattern.block_scatter(b)
                                                for b in self.blocks(model)])   # (free, nel, 9, 9)

    def initial_dofs(self):
        return np.zeros(0)

    def breakpoints(self):
        return set()

    def energies(self, model, q_full, v_full, t):
        pairs = self._pairs(q_full, v_full, t, model.speed(t)[0])
        if pairs is None:
            return {"contact": 0.0}
        return {"contact": float(np.sum(0.5 * self.c_c * pairs["area"] * pairs["gap"] ** 2))}

    # --- geometry ---------------------------------------------------------------------------
    def _centreline(self, q_full, points=None):
        local = q_full[self.dofs if points is None else self.dofs[points]].reshape(-1, 4, 2)
        S = self.shapes if points is None else self.shapes[points]
        return np.einsum("pk,pkc->pc", S[:, 0], local), local

    def _candidates(self, centreline, state):
        """(point, pulley) index pairs whose distance allows contact (a Verlet list: kept while
        no point moved more than a quarter of the margin and the pulleys did not move)."""
        cached = self._verlet
        if (cached is not None and np.array_equal(cached[0], state.center)
                and np.max(np.abs(centreline - cached[1]), initial=0.0) < 0.25 * self.margin):
            return cached[2], cached[3]
        point, pulley = self._search(centreline, state, 1.5 * self.margin)
        self._verlet = (state.center.copy(), centreline.copy(), point, pulley)
        return point, pulley

    def _search(self, centreline, state, margin):
        P = state.center.shape[0]
        reach = state.radius.max() + margin
        k = min(P, 2)
        dist, idx = cKDTree(state.center).query(centreline, k=k, distance_upper_bound=reach)
        dist, idx = dist.reshape(len(centreline), k).ravel(), idx.reshape(len(centreline), k).ravel()
        point = np.repeat(np.arange(len(centreline)), k)
        ok = idx < P
        point, pulley, dist = point[ok], idx[ok], dist[ok]
        close = dist <= state.radius[pulley] + margin
        return point[close], pulley[close]

    def _pairs(self, q_full, v_full, t, v0, load=1.0, speed=1.0, active=None):
        """Contact pairs with their kinematics (None if there are none): those with g < 0, or
        with ``active`` (frozen branches) those not frozen off."""
        state = self.pulleys.state(q_full, v_full, t, load, speed)
        if active is None:
            point, pulley = self._candidates(self._centreline(q_full)[0], state)
        else:
            pair = np.flatnonzero(active)
            point, pulley = pair // self.n_pulleys, pair % self.n_pulleys
        if point.size == 0:
            return None
        r, local = self._centreline(q_full, point)
        S = self.shapes[point]
        a = np.einsum("pk,pkc->pc", S[:, 1], local)
        stretch = np.sqrt(_dot(a, a))
        n = _perp(a) / stretch[:, None]
        m = state.center[pulley]
        side = np.where(_dot(n, m - r) >= 0.0, 1.0, -1.0)
        y = side * self.half_thickness
        d = r + y[:, None] * n - m                                      # p_c - m (eq 40)
        rho = np.sqrt(_dot(d, d))
        gap = rho - state.radius[pulley]                                # eq 41
        if active is None:
            on = gap < 0.0
            if not np.any(on):
                return None
            point, pulley, S, local, a, stretch, y, d, rho, gap = (
                v[on] for v in (point, pulley, S, local, a, stretch, y, d, rho, gap))
        frozen = None if active is None else active[point * self.n_pulleys + pulley]
        return dict(point=point, pulley=pulley, state=state, S=S, local=local,
                    vlocal=v_full[self.dofs[point]].reshape(-1, 4, 2), a=a, stretch=stretch,
                    y=y, d=d, rho=rho, gap=gap, v0=v0, area=self.area[point], frozen=frozen)

    # --- the law and its derivatives -------------------------------------------------------
    def _forces(self, c, jacobian):
        """Forces on the belt at the contact points and their derivatives (eqs 40-49)."""
        pulley, st, S = c["pulley"], c["state"], c["S"]
        a, stretch, y, v0 = c["a"], c["stretch"], c["y"], c["v0"]
        b = np.einsum("pk,pkc->pc", S[:, 2], c["local"])
        u = np.einsum("pk,pkc->pc", S[:, 0], c["vlocal"])
        w = np.einsum("pk,pkc->pc", S[:, 1], c["vlocal"])
        t = a / stretch[:, None]
        Q = _EYE - _outer(t, t)
        Dn = (_ROT @ Q) / stretch[:, None, None]                        # dn/dr'
        a_rate = w + v0 * b                                             # material rate of r'
        v_c = u + v0 * a + y[:, None] * _matvec(Dn, a_rate)            # eq 48
        d, rho = c["d"], c["rho"]
        n_r = d / rho[:, None]
        t_r = _perp(n_r)
        R = st.radius[pulley]
        omega = st.omega[pulley]
        area = c["area"]
        fN = self.c_c * area * (-c["gap"])                              # |F_N| (eqs 43-44)
        relative = st.center_velocity[pulley] - v_c                     # v_roll - v_c - R w t_r
        rate = _dot(relative, t_r) + R * omega                          # slip rate s
        frozen = c["frozen"]
        if frozen is None:
            slip = self.c_cT * area * np.abs(rate) > self.mu * fN
            sign = np.where(rate >= 0.0, 1.0, -1.0)
        else:
            slip = frozen >= self.SLIP_FORWARD
            sign = np.where(frozen == self.SLIP_BACKWARD, -1.0, 1.0)
        f_T = np.where(slip, self.mu * fN * sign, self.c_cT * area * rate)
        F_T = f_T[:, None] * t_r                                        # eq 49, tangential
        F = fN[:, None] * n_r + F_T
        # dp_c/dq (= dv_c/dq_t) = N (x) I + N' (x) y Dn
        Jp = np.zeros((len(F), 3, 2, 2))
        Jp[:, 0] = _EYE
        Jp[:, 1] = y[:, None, None] * Dn
        out = dict(F=F, F_T=F_T, rate=rate, slip=slip, sign=sign, t_r=t_r, Jp=Jp)
        if not jacobian:
            return out
        P_perp = _EYE - _outer(n_r, n_r)
        dFN_dd = self.c_c * area[:, None, None] * (-_outer(n_r, n_r)
                                                   + (-c["gap"] / rho)[:, None, None] * P_perp)
        dt_dd = (_ROT @ P_perp) / rho[:, None, None]                   # dt_roll/dd
        creep = np.where(slip, 0.0, self.c_cT * area)
        # df_T/dd: creep ds/dd on stick, mu sign dfN/dd on slip
        df_dd = (creep[:, None] * _matvec(np.swapaxes(dt_dd, 1, 2), relative)
                 - np.where(slip, self.mu * sign * self.c_c * area, 0.0)[:, None] * n_r)
        F_d = dFN_dd + _outer(t_r, df_dd) + f_T[:, None, None] * dt_dd      # dF/dd
        F_v = -creep[:, None, None] * _outer(t_r, t_r)                       # dF/dv_c
        F_w = (creep * R)[:, None] * t_r                                     # dF/domega
        # dv_c/dq at fixed rates = N' (x) (v0 I - y R G(a, a_rate)) + N'' (x) v0 y Dn
        Jv = np.zeros_like(Jp)
        Jv[:, 1] = v0 * _EYE - y[:, None, None] * (_ROT @ _curvature_operator(t, stretch, Q, a_rate))
        Jv[:, 2] = (v0 * y)[:, None, None] * Dn
        out.update(F_d=F_d, F_v=F_v, F_w=F_w, Jv=Jv, t=t, Q=Q)
        return out

    # --- assembly --------------------------------------------------------------------------
    def branches(self, model, s, previous=None, stick=False):
        """Branch of every (point, pulley) pair, flattened: OFF, STICK or SLIP_FORWARD /
        SLIP_BACKWARD by the law at state s (``stick``: every point in contact sticks, a
        first guess for steady rolling).

        Given the ``previous`` branches (those the state was solved with), a point that
        slipped one way and whose slip rate has reversed goes to STICK (it passed through
        zero relative velocity), not to slip the other way; and a point within the relative
        band ``hysteresis`` of the Coulomb bound keeps its branch.  The band stops points at
        the stick/slip switch from flipping between solver passes; it changes their friction
        force by at most that fraction of mu |F_N|."""
        out = np.zeros(self.n_branches, dtype=np.int8)
        c = self._pairs(s.q, s.v, s.t, s.v0, s.load, s.speed)
        if c is not None:
            f = self._forces(c, jacobian=False)
            slip = f["slip"] & (not stick)
            forward = f["sign"] > 0
            index = c["point"] * self.n_pulleys + c["pulley"]
            if previous is not None:
                old = previous[index]
                ratio = self.c_cT * c["area"] * np.abs(f["rate"]) / np.maximum(
                    self.mu * self.c_c * c["area"] * (-c["gap"]), 1e-300)
                was_slip = old >= self.SLIP_FORWARD
                was_forward = old == self.SLIP_FORWARD
                keep = (old != self.OFF) & (np.abs(ratio - 1.0) <= self.hysteresis)
                keep &= ~was_slip | (forward == was_forward)
                reversed_ = was_slip & (forward != was_forward)
                slip = np.where(keep, was_slip, slip & ~reversed_)
                forward = np.where(keep & was_slip, was_forward, forward)
            out[index] = np.where(slip, np.where(forward, self.SLIP_FORWARD,
                                                 self.SLIP_BACKWARD), self.STICK)
        return out

    def add(self, model, s, acc):
        c = self._pairs(s.q, s.v, s.t, s.v0, s.load, s.speed, s.active)
        if c is None:
            return
        f = self._forces(c, acc.jacobian)
        S, F, Jp = c["S"], f["F"], f["Jp"]
        np.add.at(acc.residual, self.dofs[c["point"]], -_apply_transpose(S, Jp, F))
        # the belt's torque on each free pulley is -(p_c - m) x F: residual of theta += d x F
        state, pulley, d = c["state"], c["pulley"], c["d"]
        coupled = state.dof[pulley] >= 0
        np.add.at(acc.residual, state.dof[pulley[coupled]],
                  (d[:, 0] * F[:, 1] - d[:, 1] * F[:, 0])[coupled])
        if not acc.jacobian:
            return
        dF_dq = f["F_d"][:, None] @ Jp + f["F_v"][:, None] @ f["Jv"]    # dF/dq operator
        dF_dqt = f["F_v"][:, None] @ Jp                                  # dF/dq_t operator
        # d/dq of the offset point's virtual displacement: y N'^T G(a, F^perp) N'
        curvature = np.zeros((len(F), 3, 3, 2, 2))
        curvature[:, 1, 1] = c["y"][:, None, None] * _curvature_operator(f["t"], c["stretch"],
                                                                          f["Q"], _perp(F))
        SS = _shape_products(S)
        K = -_assemble_blocks(SS, _gram_blocks(Jp, dF_dq) + curvature)
        C = -_assemble_blocks(SS, _gram_blocks(Jp, dF_dqt))
        elements = self.element[c["point"]]
        rest = ~coupled
        if np.any(rest):
            acc.add_extra("K", self._element_positions[elements[rest]], K[rest])
            acc.add_extra("C", self._element_positions[elements[rest]], C[rest])
        if np.any(coupled):
            sel = coupled
            slot = np.array([self._free_slot[k] for k in pulley[sel]])
            positions = self._coupled_positions[slot, elements[sel]]       # (n, 9, 9)
            Pd = _perp(d[sel])                                              # d(d x F)/dF
            mF = -_perp(F[sel])                                             # d(d x F)/dd
            K9 = np.zeros((sel.sum(), 9, 9))
            C9 = np.zeros_like(K9)
            K9[:, :8, :8] = K[sel]
            C9[:, :8, :8] = C[sel]
            C9[:, :8, 8] = -_apply_transpose(S[sel], Jp[sel], f["F_w"][sel])
            K9[:, 8, :8] = (_apply_transpose(S[sel], Jp[sel], mF)
                            + _apply_transpose(S[sel], dF_dq[sel], Pd))
            C9[:, 8, :8] = _apply_transpose(S[sel], dF_dqt[sel], Pd)
            C9[:, 8, 8] = _dot(Pd, f["F_w"][sel])
            acc.add_extra("K", positions, K9)
            acc.add_extra("C", positions, C9)

    # --- what the contact does (output) ----------------------------------------------------
    def report(self, model, q_full, v_full, t, v0, load=1.0, speed=1.0):
        """Per pulley: belt torque and force on it; friction power; active points."""
        P = len(self.pulleys.pulleys)
        torque, force = np.zeros(P), np.zeros((P, 2))
        out = {"torque": torque, "force": force, "friction_power": 0.0, "active": 0,
               "slipping": 0}
        c = self._pairs(q_full, v_full, t, v0, load, speed)
        if c is None:
            return out
        f = self._forces(c, jacobian=False)
        F = f["F"]
        moment = c["d"][:, 0] * F[:, 1] - c["d"][:, 1] * F[:, 0]
        np.add.at(torque, c["pulley"], -moment)
        np.add.at(force, c["pulley"], -F)
        out.update(friction_power=float(np.sum(_dot(f["F_T"], f["t_r"]) * f["rate"])),
                   active=int(c["point"].size), slipping=int(f["slip"].sum()))
        return out

    def rolling_rates(self, model, s):
        """Angular velocities at which the free pulleys would roll with the belt without slip
        (the tangential material speed at their contact points over the radius, weighted by
        the normal force): a first guess for steady solves.  {full DOF index: omega}."""
        c = self._pairs(s.q, s.v, s.t, s.v0, s.load, s.speed)
        if c is None:
            return {}
        f = self._forces(c, jacobian=False)
        state, pulley = c["state"], c["pulley"]
        belt_speed = f["rate"] - state.radius[pulley] * state.omega[pulley]   # -(v_c . t_r) + m_t . t_r
        weight = -c["gap"]
        out = {}
        for k in self.pulleys.free:
            sel = pulley == k
            if np.any(sel):
                out[int(state.dof[k])] = float(-np.sum(weight[sel] * belt_speed[sel])
                                               / np.sum(weight[sel]) / state.radius[k])
        return out

    def history(self, model, q_full, v_full, t):
        """<name>.torque (the belt's on the pulley) [N m], <name>.force_x/_y [N], and powers [W]:
        drive_power (into driven pulleys, -torque omega), shift_power (by the centre motions),
        friction_power (dissipated, F_T . (v_roll - v_c) >= 0); contact and slipping points."""
        v0 = model.speed(t)[0]
        report = self.report(model, q_full, v_full, t, v0)
        state = self.pulleys.state(q_full, v_full, t)
        out = {}
        drive = shift = 0.0
        for k, p in enumerate(self.pulleys.pulleys):
            out[f"{p.name}.torque"] = report["torque"][k]
            out[f"{p.name}.force_x"], out[f"{p.name}.force_y"] = report["force"][k]
            if p.driven:
                drive -= report["torque"][k] * state.omega[k]
            shift -= report["force"][k] @ state.center_velocity[k]
        out.update(drive_power=drive, shift_power=shift, friction_power=report["friction_power"],
                   contact_points=report["active"], slipping_points=report["slipping"])
        return out

    def fields(self, model, q_full, x, t=None):
        return {"contact_pressure": self.pressure(model, q_full, x, t)}

    def pressure(self, model, q_full, x, t=None, load=1.0, speed=1.0):
        """Contact pressure c_c max(-g, 0) [Pa] at arc lengths x (the law of eq 43)."""
        state = self.pulleys.state(q_full, np.zeros_like(q_full), t, load, speed)
        r, a = model.mesh.evaluate(q_full[:self.n_belt], x, 1)
        r, a = r.T, a.T
        n = _perp(a) / np.sqrt(_dot(a, a))[:, None]
        pressure = np.zeros(len(x))
        for k in range(len(state.radius)):
            m = state.center[k]
            side = np.where(_dot(n, m - r) >= 0.0, 1.0, -1.0)
            p = r + (side * self.half_thickness)[:, None] * n
            gap = np.sqrt(_dot(p - m, p - m)) - state.radius[k]
            pressure = np.maximum(pressure, self.c_c * np.maximum(-gap, 0.0))
        return pressure


def _curvature_operator(t, stretch, Q, z):
    """G(a, z) = [(t.z) Q + t (Qz)^T + (Qz) t^T] / |a|^2 for every point.

    With Dn = dn/dr' = R (I - t t^T) / |r'| (R the +90 degree rotation) it gives the second
    derivatives of the offset surface point: d(Dn z)/da = -R G(a, z) and d(Dn^T F)/da =
    G(a, F^perp).
    """
    Qz = _matvec(Q, z)
    tz = _dot(t, z)
    return (tz[:, None, None] * Q + _outer(t, Qz) + _outer(Qz, t)) / (stretch**2)[:, None, None]
