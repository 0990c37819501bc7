"""What every written value means: the columns of history.csv, profile.csv, nodes.csv,
sweep.csv and modes.csv, the values of summary.json and the arrays of the .vtu files, each
with its SI unit, meaning and sign.

The writers take their unit labels from here (``unit``: the .vtu files' ``UNITS_LABEL``,
``label``: the axes and colour bars of the pictures); ``skfem-belt columns`` prints the table
and docs/columns.md is generated from it (``markdown``).  The CSV headers are the bare names
(a contract with the tools that read them): the units are here.

A name may hold placeholders for what a scene names: ``<pulley>`` (a ``[[pulley]]``),
``<probe>`` and ``<quantity>`` (a ``[[probe]]`` and one of its quantities, whose unit is that
quantity's), ``<term>`` (a ``[[term]]``), ``<parameter>`` (a swept scene key, in the unit the
scene gives it).  Angles, moments and rotation rates are counter-clockwise positive (about
+z of the x-y plane).  A new column is one line in ``COLUMNS``.
"""
import re
from dataclasses import dataclass

HISTORY, PROFILE, NODES, SWEEP, MODES, SUMMARY = ("history.csv", "profile.csv", "nodes.csv",
                                                  "sweep.csv", "modes.csv", "summary.json")
BELT_VTU, PULLEYS_VTU = "belt.vtu", "pulleys.vtu"        # also each frame of belt.pvd
FILES = (HISTORY, PROFILE, NODES, BELT_VTU, PULLEYS_VTU, SWEEP, MODES, SUMMARY)
FIELDS = (PROFILE, BELT_VTU)                                 # the belt's fields along x


@dataclass(frozen=True)
class Column:
    """One written value: ``name`` (with placeholders), SI ``unit`` ("-": a number or a text),
    ``meaning``, ``sign`` (its convention, "" if it has none), the ``files`` it is in, and the
    short ``text`` of pictures' axes (default: the meaning)."""

    name: str
    unit: str
    meaning: str
    sign: str
    files: tuple
    text: str = None

    def matches(self, name):
        return _pattern(self.name).fullmatch(name) is not None


def _pattern(name):
    parts = re.split(r"(<\w+>)", name)
    return re.compile("".join("[^,]+?" if p.startswith("<") else re.escape(p) for p in parts))


C = Column
COLUMNS = (
    # time loop (history.csv)
    C("t", "s", "time", "", (HISTORY,), "time t"),
    C("dt", "s", "size of the step that ended at t", "", (HISTORY,)),
    C("newton_iterations", "-", "Newton iterations of the step (summary: of the whole run)", "",
      (HISTORY, SUMMARY, SWEEP)),
    C("time_error", "-", "the step's local time error estimate, relative to the unknowns' "
      "scale ([analysis] time_tolerance)", ">= 0", (HISTORY,)),
    C("kinetic_energy", "J", "kinetic energy of the belt", ">= 0", (HISTORY,)),
    C("strain_energy", "J", "strain energy of the belt (axial and bending)", ">= 0", (HISTORY,)),
    C("gravity_energy", "J", "potential energy of gravity, -f_g . q", "", (HISTORY,)),
    C("pulley_kinetic_energy", "J", "kinetic energy of the free pulleys' rotation", ">= 0",
      (HISTORY,)),
    C("contact_energy", "J", "energy of the contact penalty springs, c_c A_c gap^2 / 2", ">= 0",
      (HISTORY,)),
    C("<term>_energy", "J", "energy of a user's term ([[term]] energy)", "", (HISTORY,)),
    C("<term>.power", "W", "power of a user's term on the belt, -f_term . q_t", "> 0: into the "
      "belt", (HISTORY,)),
    C("belt_angular_momentum", "kg m^2/s", "angular momentum of the belt about the origin",
      "counter-clockwise > 0", (HISTORY,)),
    C("tangential_displacement", "m", "mean nodal displacement along the reference tangents: "
      "the configuration's drift through the mesh (transport elements)", "> 0: towards "
      "increasing x", (HISTORY,)),
    C("v0", "m/s", "transport speed of the mesh's material (eq 6)", "> 0: material runs "
      "towards increasing x", (HISTORY, MODES, SUMMARY), "transport speed v0"),
    C("<pulley>.angle", "rad", "rotation angle of the pulley", "counter-clockwise > 0",
      (HISTORY,)),
    C("<pulley>.omega", "rad/s", "angular velocity of the pulley (sweep: at the end)",
      "counter-clockwise > 0", (HISTORY, SWEEP), "angular velocity omega"),
    C("<pulley>.torque", "N m", "torque of the belt's contact forces on the pulley about its "
      "centre, as the time scheme applied it over the step that ends at t (at its stage; "
      "sweep: at the end)", "counter-clockwise > 0", (HISTORY, SWEEP)),
    C("<pulley>.force_x", "N", "x component of the belt's contact force on the pulley, at the "
      "step's stage", "", (HISTORY,)),
    C("<pulley>.force_y", "N", "y component of the belt's contact force on the pulley, at the "
      "step's stage", "", (HISTORY,)),
    C("<pulley>.torque_end", "N m", "the belt's torque on the pulley in the state at t "
      "(sampled: aliases where the contact rings near the step's frequency)",
      "counter-clockwise > 0", (HISTORY,)),
    C("<pulley>.force_x_end", "N", "x of the belt's force on the pulley in the state at t", "",
      (HISTORY,)),
    C("<pulley>.force_y_end", "N", "y of the belt's force on the pulley in the state at t", "",
      (HISTORY,)),
    C("<pulley>.load_torque", "N m", "free pulley: the load torque T_load(t) sgn(omega) at the "
      "step's stage", "opposes the rotation", (HISTORY,)),
    C("<pulley>.damping_torque", "N m", "free pulley: the bearing damping's c omega at the "
      "step's stage", "opposes the rotation", (HISTORY,)),
    C("drive_power", "W", "power the driven (prescribed) pulleys put in, -torque omega, at the "
      "step's stage", "> 0: into the belt", (HISTORY,)),
    C("load_power", "W", "power of the free pulleys' load torques and bearing damping, "
      "-(load_torque + damping_torque) omega", "< 0: taken out of the drive", (HISTORY,)),
    C("shift_power", "W", "power of the pulley centres' prescribed motion on the belt, "
      "-force . m_t", "> 0: into the belt", (HISTORY,)),
    C("friction_power", "W", "power dissipated by contact friction, F_T . (v_roll - v_c)",
      ">= 0", (HISTORY,)),
    C("transport_energy", "J", "transport elements: 1/2 q_t . M q_t (the mesh points' "
      "kinetic energy, which the discrete equations balance) minus kinetic_energy", "",
      (HISTORY,)),
    C("drive_work", "J", "work of the driven pulleys since t = 0, -torque dtheta per step",
      "> 0: into the belt", (HISTORY,)),
    C("shift_work", "J", "work of the pulley centres' prescribed motion, -force . dm per step",
      "> 0: into the belt", (HISTORY,)),
    C("load_work", "J", "work of the free pulleys' load torques, -load_torque dtheta per step",
      "<= 0: against the rotation", (HISTORY,)),
    C("damping_work", "J", "work of the bearing damping and of the belt's material damping",
      "<= 0", (HISTORY,)),
    C("friction_work", "J", "work of contact friction, -h F_T . (v_roll - v_c) per step",
      "<= 0: dissipated", (HISTORY,)),
    C("release_work", "J", "work of the change of the stress-free curvature (release_times): "
      "V(q_bar, K0(t_n+1)) - V(q_bar, K0(t_n)) per step", "> 0: into the belt", (HISTORY,)),
    C("transport_work", "J", "transport elements: work of the transport terms (eq 30) and of "
      "friction in the material's transport through the mesh, -h F_T . v0 p_c'", "",
      (HISTORY,)),
    C("<term>_work", "J", "work of a user's term without an energy, -f . dq per step",
      "> 0: into the belt", (HISTORY,)),
    C("numerical_work", "J", "what the time scheme itself adds or dissipates, dT - M a_bar . "
      "dq + dV - f(q_bar) . dq per step, from the scheme's own quantities", "> 0: added",
      (HISTORY,)),
    C("max_penetration", "m", "deepest penetration of the belt's contact surface into any "
      "pulley (summary: over the run, with max_penetration_at {pulley, t})", ">= 0",
      (HISTORY, SUMMARY, SWEEP)),
    C("contact_points", "-", "contact points touching a pulley", "", (HISTORY,)),
    C("slipping_points", "-", "contact points slipping on a pulley", "", (HISTORY,)),
    C("<probe>.<quantity>", "<quantity>", "a [[probe]]'s quantity at its point", "as the "
      "quantity's", (HISTORY,)),
    # along the belt (profile.csv, nodes.csv, belt.vtu)
    C("x", "m", "reference arc length", "", (PROFILE, NODES, BELT_VTU),
      "reference arc length x"),
    C("rx", "m", "x of the centreline r", "", (PROFILE, NODES)),
    C("ry", "m", "y of the centreline r", "", (PROFILE, NODES)),
    C("drx", "-", "x of the slope r' = dr/dx (|r'| = 1 + strain)", "", (NODES,)),
    C("dry", "-", "y of the slope r' = dr/dx", "", (NODES,)),
    C("displacement", "m", "r - r_reference (vector, z = 0)", "", (BELT_VTU,)),
    C("velocity", "m/s", "material velocity r_t + v0 r' (vector, eq 48; pulleys: rigid-body "
      "velocity of the rim and spoke)", "", (BELT_VTU, PULLEYS_VTU)),
    C("speed", "m/s", "belt (material) speed, |r_t + v0 r'|", ">= 0", FIELDS, "belt speed"),
    C("axial_force", "N", "axial force N, recovered from each element's equilibrium (its "
      "end forces; skfem_belt/recovery.py)", "> 0: tension", FIELDS, "axial force"),
    C("bending_moment", "N m", "bending moment M, recovered from each element's equilibrium",
      "> 0: bends counter-clockwise along x", FIELDS, "bending moment"),
    C("axial_force_strain", "N", "EA eps at the point (eq 35; carries the element's parasitic "
      "oscillation of the strain under bending)", "> 0: tension", FIELDS,
      "axial force EA eps"),
    C("bending_moment_strain", "N m", "EI (K - K0) at the point", "> 0: bends "
      "counter-clockwise along x", FIELDS, "bending moment EI (K - K0)"),
    C("curvature", "1/m", "material curvature K = r' x r'' / |r'|^2 (eq 36)", "> 0: turns "
      "counter-clockwise along x", FIELDS, "curvature K"),
    C("contact_pressure", "Pa", "c_c max(-gap, 0) against the pulley penetrated deepest "
      "(eq 43)", ">= 0", FIELDS, "contact pressure"),
    C("slip_velocity", "m/s", "belt surface minus pulley rim velocity along the belt tangent "
      "(eqs 47-48); NaN off contact", "> 0: the belt runs ahead towards increasing x", FIELDS,
      "slip velocity"),
    # pulleys.vtu
    C("pulley", "-", "index of the pulley in the scene's [[pulley]] list", "", (PULLEYS_VTU,)),
    C("angle", "rad", "rotation angle of the pulley (its spoke's direction)",
      "counter-clockwise > 0", (PULLEYS_VTU,), "pulley angle"),
    C("omega", "rad/s", "angular velocity of the pulley (modes.csv: angular frequency of the "
      "mode, Im lambda)", "counter-clockwise > 0", (PULLEYS_VTU, MODES),
      "angular velocity omega"),
    # modes.csv
    C("mode", "-", "number of the mode at this v0, by frequency", "", (MODES,)),
    C("growth", "1/s", "growth rate Re lambda of the mode", "> 0: unstable", (MODES,),
      "growth rate Re lambda"),
    # sweep.csv (and the summary's scalar values, which it repeats)
    C("case", "-", "the case's name, its folder in the study", "", (SWEEP,)),
    C("<parameter>", "as the key", "a swept scene key's value (empty: the scene's own)", "",
      (SWEEP,)),
    C("status", "-", "\"ok\", or the one-line reason the case failed", "", (SWEEP,)),
    C("failure", "-", "empty if ok, else stopped (by the solver), refused (the scene or its "
      "folder) or crashed", "", (SWEEP,)),
    C("cpu_time_s", "s", "CPU time of the process that ran the case", "", (SWEEP,)),
    C("warnings", "-", "summary.json: what may make the result wrong, one line each; "
      "sweep.csv: how many", "", (SUMMARY, SWEEP)),
    C("first_warning", "-", "the first of the case's warnings (empty: none)", "", (SWEEP,)),
    # summary.json
    C("kind", "-", "the analysis: static, stationary, dynamic or modes", "", (SUMMARY, SWEEP)),
    C("converged", "-", "whether the analysis reached its end", "", (SUMMARY, SWEEP)),
    C("interrupted", "-", "stopped by Ctrl-C (dynamic: continue with --resume)", "",
      (SUMMARY, SWEEP)),
    C("error", "-", "why the solver stopped (only if it did)", "", (SUMMARY,)),
    C("wall_time_s", "s", "wall time of the analysis (sweep: of the whole case)", "",
      (SUMMARY, SWEEP)),
    C("scene", "-", "the scene as run, overrides applied", "", (SUMMARY,)),
    C("scheme", "-", "time integration scheme", "", (SUMMARY, SWEEP)),
    C("alpha_m", "-", "generalised-alpha parameter alpha_m of the scheme", "", (SUMMARY, SWEEP)),
    C("alpha_f", "-", "generalised-alpha parameter alpha_f of the scheme", "", (SUMMARY, SWEEP)),
    C("beta", "-", "Newmark parameter beta of the scheme", "", (SUMMARY, SWEEP)),
    C("gamma", "-", "Newmark parameter gamma of the scheme", "", (SUMMARY, SWEEP)),
    C("t", "s", "time of the final state", "", (SUMMARY, SWEEP)),
    C("steps", "-", "time steps taken", "", (SUMMARY, SWEEP)),
    C("stats", "-", "the time loop's counts and times (steps, rejections by reason, "
      "evaluations, factorizations, ..._time_s [s])", "", (SUMMARY,)),
    C("time_error_max", "-", "largest time_error of the run's steps", ">= 0", (SUMMARY, SWEEP)),
    C("initial_newton_iterations", "-", "Newton iterations of the initial static or "
      "stationary state", "", (SUMMARY, SWEEP)),
    C("initial_state", "-", "the state file the run started from", "", (SUMMARY, SWEEP)),
    C("resumed_at_t", "s", "time a resumed run continued from", "", (SUMMARY, SWEEP)),
    C("adapt", "-", "the mesh adaptation: tolerance, levels (elements, estimate, "
      "newton_iterations, ...), final elements and estimate", "", (SUMMARY,)),
    C("load_factor", "-", "load factor reached (1: the full load)", "", (SUMMARY, SWEEP)),
    C("load_steps", "-", "load steps taken", "", (SUMMARY, SWEEP)),
    C("continuation", "-", "how the load path was continued past a limit point", "",
      (SUMMARY,)),
    C("stability", "-", "lowest eigenvalues along the load path and the critical load "
      "factor", "", (SUMMARY,)),
    C("v0_target", "m/s", "the transport speed prescribed", "", (SUMMARY, SWEEP)),
    C("v0_prescribed", "m/s", "the scene's transport speed, where v0 is the drift-free one "
      "the stationary analysis found", "", (SUMMARY, SWEEP)),
    C("speed_factor", "-", "the fraction of the prescribed speeds (v0, the driven pulleys' "
      "omega) the stationary state is at (1: all of them)", "", (SUMMARY, SWEEP)),
    C("written_state", "-", "which state the files hold when the continuation stopped", "",
      (SUMMARY, SWEEP)),
    C("pulleys", "-", "per pulley: omega [rad/s] and torque [N m] of the steady state", "",
      (SUMMARY,)),
    C("balance", "-", "dynamic runs: the final energies and works [J], energy_change_J, "
      "input_work_J (the positive works), residual_J and residual_share (Newton's leftover "
      "R . dq), numerical_share (numerical_work / input)", "", (SUMMARY,)),
    C("max_penetration_at", "-", "where the deepest penetration was: the pulley's name and "
      "(dynamic) the time t [s]", "", (SUMMARY,)),
    C("gauge_force", "N", "force of the gauge spring that fixes the loop's position", "",
      (SUMMARY, SWEEP)),
    C("speeds", "-", "per transport speed v0 its stability", "", (SUMMARY,)),
    C("divergence", "-", "whether a divergence (static buckling) speed was found", "",
      (SUMMARY, SWEEP)),
    C("divergence_v0", "m/s", "the first divergence speed", "", (SUMMARY, SWEEP)),
    C("flutter", "-", "whether a flutter speed was found", "", (SUMMARY, SWEEP)),
    C("flutter_v0", "m/s", "the first flutter speed", "", (SUMMARY, SWEEP)),
)
del C


def find(name, file=None):
    """The ``Column`` that ``name`` (as written, e.g. "driver.omega") is, in ``file`` (one of
    FILES) or any; None if it is not in the table.  Exact names come before placeholders."""
    candidates = [c for c in COLUMNS if file is None or file in c.files]
    exact = next((c for c in candidates if c.name == name), None)
    return exact or next((c for c in candidates if c.matches(name)), None)


def _exact(name):
    column = next((c for c in COLUMNS if c.name == name), None)
    if column is None:
        raise KeyError(f"{name}: not in skfem_belt.columns.COLUMNS")
    return column


def unit(name):
    """SI unit of a quantity written to .vtu, .csv and pictures ("-": none)."""
    return _exact(name).unit


def label(name):
    """Axis or colour-bar label of a written quantity, e.g. "axial force [N]"."""
    column = _exact(name)
    text = column.text or column.meaning
    return text if column.unit == "-" else f"{text} [{column.unit}]"


def markdown():
    """docs/columns.md: one table per file."""
    lines = ["# Output columns", "",
             "Generated from `skfem_belt/columns.py` (`skfem-belt columns` prints the same); "
             "do not edit.", "", __doc__.split("\n\n", 1)[1].strip(), ""]
    for file in FILES:
        lines += [f"## {file}", "", "| name | unit | meaning | sign |",
                  "| --- | --- | --- | --- |"]
        lines += [f"| `{c.name}` | {c.unit} | {c.meaning} | {c.sign} |"
                  for c in COLUMNS if file in c.files]
        lines.append("")
    return "\n".join(lines)


def text_table():
    """The table for a terminal: per file, name, unit, meaning and sign."""
    lines = []
    for file in FILES:
        lines.append(f"{file}:")
        for c in COLUMNS:
            if file in c.files:
                sign = f" ({c.sign})" if c.sign else ""
                lines.append(f"  {c.name:26s} {c.unit:10s} {c.meaning}{sign}")
    return "\n".join(lines)
