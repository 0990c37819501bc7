"""Random mutations of valid scenes give a model or a one-line SceneError, never a traceback
(the scene reader, the schema and the model builder together)."""
import copy
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import skfem_belt as sb
from skfem_belt.analyses import check

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCENES = ["cantilever_tip_moment", "moving_string_sag", "moving_string_modes",
          "paper_belt_drive_ale", "user_term_foundation/foundation"]
BASE = {name: sb.load_scene(EXAMPLES / f"{name}.toml").data for name in SCENES}

VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                   st.lists(st.floats(-1e3, 1e3), max_size=3),
                   st.dictionaries(st.text(max_size=6), st.integers(), max_size=2))


def paths(data, prefix=()):
    """Every (path, value) of a nested scene dict (lists of tables by index)."""
    for key, value in data.items():
        here = prefix + (key,)
        yield here
        if isinstance(value, dict):
            yield from paths(value, here)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                yield from paths(item, here + (i,))


def container(data, path):
    for key in path[:-1]:
        data = data[key]
    return data


@st.composite
def mutated_scene(draw):
    name = draw(st.sampled_from(SCENES))
    data = copy.deepcopy(BASE[name])
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(list(paths(data))))
        parent = container(data, where)
        action = draw(st.sampled_from(["delete", "replace", "scale", "unknown"]))
        key = where[-1]
        if action == "delete":
            del parent[key]
        elif action == "replace":
            parent[key] = draw(VALUES)
        elif action == "scale" and isinstance(parent[key], (int, float)) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1.0, 0.0, 1e-9, 1e9]))
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(VALUES)
    return name, data


def mutation(name, change):
    """A scene of BASE changed by ``change(data)``: a case the fuzzer once found."""
    data = copy.deepcopy(BASE[name])
    change(data)
    return name, data


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_scene())
@example(mutation("cantilever_tip_moment", lambda d: d["support"][0].update(fix=[])))
@example(mutation("cantilever_tip_moment", lambda d: d["belt"].update({"\x1e\r": None})))
def test_a_mutated_scene_builds_or_says_why_in_one_line(case):
    name, data = case
    try:
        scene = sb.Scene.from_dict(data, source=EXAMPLES / f"{name}.toml")
        model = sb.build_model(scene)
        check(scene, model)
    except sb.SceneError as err:
        message = str(err)
        assert message and all(line.strip() for line in message.splitlines()), message
        return
    assert np.isfinite(model.residual(model.initial())).all()
