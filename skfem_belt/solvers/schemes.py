"""The generalised-alpha family of implicit schemes for M q_tt + N(q, q_t, t) = 0.

One step from (q_n, v_n, a_n) to t_{n+1} = t_n + h (Chung & Hulbert 1993):

    q_{n+1} = q_n + h v_n + h^2 ((1/2 - beta) a_n + beta a_{n+1})
    v_{n+1} = v_n + h ((1 - gamma) a_n + gamma a_{n+1})
    R(q_{n+1-af}, v_{n+1-af}, a_{n+1-am}, t_{n+1-af}) = 0,   y_{n+1-a} = (1 - a) y_{n+1} + a y_n.

Members: Newmark (am = af = 0; the trapezoidal rule beta = 1/4, gamma = 1/2 conserves the
energy of linear systems), HHT-alpha (am = 0) and generalised-alpha, both second-order and
with a spectral radius rho_inf in [0, 1] at infinite frequency: per step, the highest modes
are multiplied by rho_inf.  The unknown of the step is q_{n+1}.

The local error of a step in q (Zienkiewicz & Xie 1991): q_{n+1} differs from the Taylor
series of the exact motion by (beta - 1/6) h^3 dq/dt^3 + O(h^4), and h (a_{n+1} - a_n)
estimates h^2 dq/dt^3, so ``local_error`` = (beta - 1/6) h^2 (a_{n+1} - a_n): the difference
of the corrector and the predictor q_n + h v_n + h^2 a_n / 2 times (beta - 1/6) / beta, at no
cost beyond the step.

``BackwardEuler`` takes the step after a kink of a prescribed function where the scheme's
fails: it does not use the incoming acceleration, which at a kink is the impulsive one of the
new piece (a prescribed velocity that jumps against a stiff damper, such as sticking contact,
gives accelerations that last microseconds), and it is L-stable, so that transient is damped
in one step.  First order: one such step costs no order of the run.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class Scheme:
    alpha_m: float
    alpha_f: float
    beta: float
    gamma: float
    name: str = "newmark"

    @classmethod
    def newmark(cls, beta=0.25, gamma=0.5):
        if not (0.0 < beta <= 0.5 and 0.5 <= gamma <= 1.0):
            raise ValueError(f"Newmark needs 0 < beta <= 1/2 and 1/2 <= gamma <= 1 (got "
                             f"beta={beta}, gamma={gamma})")
        return cls(0.0, 0.0, beta, gamma, "newmark")

    @classmethod
    def trapezoidal(cls):
        return cls.newmark(0.25, 0.5)

    @classmethod
    def hht(cls, rho_inf):
        """HHT-alpha; rho_inf in [1/2, 1] (alpha = (1 - rho_inf) / (1 + rho_inf) <= 1/3)."""
        if not 0.5 <= rho_inf <= 1.0:
            raise ValueError(f"HHT-alpha needs 1/2 <= rho_inf <= 1, got {rho_inf}")
        alpha = (1.0 - rho_inf) / (1.0 + rho_inf)
        return cls(0.0, alpha, 0.25 * (1.0 + alpha) ** 2, 0.5 + alpha, "hht")

    @classmethod
    def generalized_alpha(cls, rho_inf):
        if not 0.0 <= rho_inf <= 1.0:
            raise ValueError(f"generalised-alpha needs 0 <= rho_inf <= 1, got {rho_inf}")
        am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
        af = rho_inf / (rho_inf + 1.0)
        return cls(am, af, 0.25 * (1.0 - am + af) ** 2, 0.5 - am + af, "generalized_alpha")

    def predict(self, q, v, a, h):
        """Start of Newton: q_{n+1} of an unchanged velocity.

        Not of an unchanged acceleration: for a mode with omega h >> 1 that start is off by
        (omega h)^2 / 2 times its amplitude, and Newton can converge to another root of the
        step equations (a folded belt)."""
        return q + h * v

    def rates(self, q_new, q, v, a, h):
        """a_{n+1} and v_{n+1} that go with a trial q_{n+1}."""
        a_new = (q_new - q - h * v) / (self.beta * h * h) - (0.5 / self.beta - 1.0) * a
        v_new = v + h * ((1.0 - self.gamma) * a + self.gamma * a_new)
        return v_new, a_new

    def local_error(self, a_new, a, h):
        """Estimate of the local error of q_{n+1} (see the module's docstring)."""
        return (self.beta - 1.0 / 6.0) * h * h * (a_new - a)

    def stage(self, q_new, v_new, a_new, q, v, a, t, h):
        """Where the residual is evaluated: (q, v, a, t) at the scheme's intermediate point."""
        af, am = self.alpha_f, self.alpha_m
        return ((1.0 - af) * q_new + af * q, (1.0 - af) * v_new + af * v,
                (1.0 - am) * a_new + am * a, t + (1.0 - af) * h)

    def coefficients(self, h):
        """(cK, cC, cM): d(residual)/d q_{n+1} = cK K + cC C + cM M."""
        af, am = self.alpha_f, self.alpha_m
        return ((1.0 - af), (1.0 - af) * self.gamma / (self.beta * h),
                (1.0 - am) / (self.beta * h * h))


@dataclass(frozen=True)
class BackwardEuler:
    """v_{n+1} = v_n + h a_{n+1}, q_{n+1} = q_n + h v_{n+1}, R(q_{n+1}, v_{n+1}, a_{n+1},
    t_{n+1}) = 0: first order, L-stable, independent of a_n (the interface of ``Scheme``).

    Its local error in q is h^2 a / 2 + O(h^3): ``local_error`` is the difference from the
    second-order q_n + h v_n + h^2 a_{n+1} / 2 of the same end acceleration, an embedded
    estimate that does not trust a_n either."""

    name: str = "backward_euler"

    def predict(self, q, v, a, h):
        return q + h * v

    def rates(self, q_new, q, v, a, h):
        v_new = (q_new - q) / h
        return v_new, (v_new - v) / h

    def local_error(self, a_new, a, h):
        return 0.5 * h * h * a_new

    def stage(self, q_new, v_new, a_new, q, v, a, t, h):
        return q_new, v_new, a_new, t + h

    def coefficients(self, h):
        return 1.0, 1.0 / h, 1.0 / (h * h)
