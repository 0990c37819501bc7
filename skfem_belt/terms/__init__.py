"""The model's physics, one ``Term`` per physical idea (the protocol: ``terms.base``).

    inertia     rhoA r_tt (eq 30)                    transport  2 v0 r'_t, v0^2 r'' (eqs 29-30)
    elastic     elastica forces (eq 39)              damping    material strain-rate damping
    gravity     rhoA g                               loads      nodal dead and follower loads
    gauge       a steady-only spring of a free loop

Pulleys (``skfem_belt.pulleys``) and roll contact (``skfem_belt.contact``) are terms too, and
a user's own weak form is a ``FormTerm``.
"""
from .base import ANALYSES, Accumulator, Conditions, State, Term
from .damping import MaterialDamping
from .elastic import Elastica
from .form_term import FormTerm, TermError
from .gauge import GaugeSpring
from .gravity import Gravity
from .inertia import BeltInertia
from .loads import NodalLoad, NodalLoads
from .transport import TransportInertia


def belt_terms(section, *, K0=0.0, K0_release=None, loads=(), gravity=None, moving=False,
               transport_form="eq30", inertia=True, assembly="fast"):
    """The terms of a belt: only those the arguments ask for (no transport terms unless
    ``moving``, no damping without damping coefficients, no gravity without g, no inertia
    unless ``inertia``)."""
    terms = [BeltInertia()] if inertia else []
    terms.append(Elastica(K0, K0_release, assembly))
    if moving:
        terms.append(TransportInertia(transport_form))
    if section.has_damping:
        terms.append(MaterialDamping(assembly))
    if gravity is not None:
        terms.append(Gravity(gravity))
    if loads:
        terms.append(NodalLoads(loads))
    return terms


__all__ = ["ANALYSES", "Accumulator", "BeltInertia", "Conditions", "Elastica", "FormTerm",
           "GaugeSpring", "Gravity", "MaterialDamping", "NodalLoad", "NodalLoads", "State", "Term",
           "TermError", "TransportInertia", "belt_terms"]
