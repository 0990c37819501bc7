"""The steady equations of a model: eq 31 and the pulleys' torque balance.

A stationary state has zero velocities and accelerations at every mesh point; the pulleys'
angles are cyclic (nothing depends on them, only on their rates), so in their place the
unknowns z hold the angular velocities.  ``SteadyProblem`` turns the model's evaluation at
t = None (see ``terms.base.State``) into the residual and Jacobian of z that Newton solves:
the Jacobian column of a cyclic unknown is the velocity derivative of the residual.
"""
import numpy as np


class SteadyProblem:
    """The steady equations of ``model`` under ``conditions`` (a ``terms.base.Conditions``)."""

    def __init__(self, model, conditions):
        self.model = model
        self.conditions = conditions

    def split(self, z):
        """(q, v) free vectors of a stationary unknown z: cyclic DOFs hold their rate."""
        model = self.model
        q, v = np.array(z, dtype=float), np.zeros(model.n)
        v[model.cyclic] = q[model.cyclic]
        q[model.cyclic] = 0.0
        return q, v

    def equations(self, z, jacobian=True, active=None):
        """Residual and (with ``jacobian``) Jacobian of the steady equations at z."""
        model = self.model
        q, v = self.split(z)
        if not jacobian or model.cyclic.size == 0:
            return model.evaluate(q, v, None, None, self.conditions, jacobian=jacobian,
                                  active=active)
        R, mats = model.evaluate(q, v, None, None, self.conditions, separate=True, active=active)
        data = np.where(model.cyclic_columns, mats["C"].data, mats["K"].data)
        return R, model.pattern.matrix(data)

    def guess(self, z):
        """z with its cyclic entries (pulley angular velocities) set to rolling without slip,
        where a term can tell (a start for steady solves)."""
        model = self.model
        q, v = self.split(z)
        state = model.state(q, v, None, None, self.conditions)
        z = np.array(z, dtype=float)
        for term in model.terms:
            for dof, rate in term.rolling_rates(model, state).items():
                z[model.pattern.reduced[dof]] = rate
        return z

    def branches(self, z, previous=None, stick=None):
        """Branches at a steady state; without ``previous`` (the start of a solve) every point
        in contact is taken to stick (the usual state of steady rolling) unless ``stick`` is
        False."""
        q, v = self.split(z)
        stick = previous is None if stick is None else stick
        return self.model.branches(q, v, None, None, self.conditions, previous=previous,
                                   stick=stick)
