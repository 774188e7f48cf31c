"""The Python package: the same numbers as the FMU (the Rust core behind the FMI), configs
from dicts, TOML and paths, errors that name the field, pickling, bad input refused."""

import copy
import importlib.metadata
import pathlib
import pickle
import re

import numpy as np
import pytest

import safehri
from conftest import ROOT, FmuAgent, crossing, same_output, step_crossing


def test_a_step_gives_a_bounded_control_and_every_channel_of_the_contract():
    agent = safehri.Agent()
    out = step_crossing(agent, 0)
    assert isinstance(out.u, np.ndarray) and out.u.shape == (2,) and out.u.dtype == np.float64
    u_max = agent.config["robot"]["u_max"]
    assert np.all(np.abs(out.u) <= u_max + 1e-12)
    # The keys are the core's channel table, in its order; values by kind.
    names = [c[0] for c in safehri.STEP_CHANNELS]
    assert out.keys() == names and "u" in names and "steps" in out
    assert isinstance(out["steps"], int) and out.steps == 1
    assert isinstance(out.intervention, bool) and isinstance(out.phi, float)
    assert np.isnan(out.objective)  # risk-neutral: no objective
    assert out.backstop_phi < 0.0
    person = out.humans[0]
    assert list(person) == [c[0] for c in safehri.HUMAN_CHANNELS]
    assert person["human_pred"].shape == (4,) and person["human_cov"].shape == (4, 4)
    np.testing.assert_allclose(person["human_pred_std"], np.sqrt(np.diag(person["human_cov"])))
    robot, _, human, _ = crossing(0)
    assert person["distance"] == pytest.approx(np.linalg.norm(robot[:2] - human[:2]))
    assert out.distance == person["distance"]
    with pytest.raises(AttributeError, match="no channel `bogus`"):
        out.bogus


@pytest.mark.parametrize("strategy", ["risk_neutral", "risk_seeking"])
def test_steps_equal_the_fmu_on_a_scripted_scene(fmu, strategy):
    # The FMU is the Rust core behind FMI value references: stepping both through the same
    # 60 periods of the crossing scene gives the same numbers, channel by channel.
    text = f'[explore]\nstrategy = "{strategy}"\n'
    agent = safehri.Agent(text)
    ref = FmuAgent(fmu, text)
    interventions = 0
    try:
        for k in range(60):
            robot, goal, human, human_goal = crossing(k)
            out = agent.step(robot=robot, robot_goal=goal, humans=human[None], human_goals=human_goal[None])
            f = ref.step(robot, goal, human, human_goal)
            got = {"u.x": out.u[0], "u.y": out.u[1], "reference.x": out.reference[0],
                   "reference.y": out.reference[1], "phi": out.phi, "distance": out.distance,
                   "lambda_sea": out.lambda_sea, "prediction_error": out.humans[0]["prediction_error"],
                   "theta_uncertainty": out.humans[0]["theta_uncertainty"],
                   "reachable_set": out.reachable_set, "interventions": out.interventions}
            for i, axis in enumerate(["x", "y", "vx", "vy"]):
                got[f"human_pred.{axis}"] = out.humans[0]["human_pred"][i]
            for name, value in got.items():
                assert value == pytest.approx(f[name], rel=1e-12, abs=1e-12), (k, name)
            interventions = out.interventions
    finally:
        ref.close()
    # The scene makes the monitor act: the comparison covers the constrained path too.
    assert interventions > 0


def test_config_from_dict_toml_text_and_paths(tmp_path):
    assert safehri.Agent().config == safehri.default_config()
    from_dict = safehri.Agent({"dt": 0.05, "safety": {"d_min": 1.5}})
    assert from_dict.config["dt"] == 0.05 and from_dict.config["safety"]["d_min"] == 1.5
    from_toml = safehri.Agent("dt = 0.05\n[safety]\nd_min = 1.5\n")
    assert from_toml.config == from_dict.config
    toml_file = tmp_path / "c.toml"
    toml_file.write_text(from_dict.config_toml())
    json_file = tmp_path / "c.json"
    json_file.write_text('{"dt": 0.05, "safety": {"d_min": 1.5}}')
    for path in (toml_file, str(toml_file), json_file, str(json_file)):
        assert safehri.Agent(path).config == from_dict.config, path
    # The repository's own configs load.
    for path in sorted((ROOT / "configs").glob("*.toml"))[:3]:
        safehri.check_config(path)
    spatial = safehri.Agent({"dim": 3, "humans": 2})
    assert (spatial.dim, spatial.humans) == (3, 2)


@pytest.mark.parametrize("config, field", [
    ({"safety": {"d_min": -1.0}}, "safety.d_min"),
    ({"dt": float("nan")}, "dt"),
    ({"safety": {"d_min": "far"}}, "safety.d_min"),
    ({"explore": {"strategy": "brave"}}, "explore.strategy"),
    ({"humans": 0}, "humans"),
    ("[estimator]\nforgetting = 1.5\n", "estimator.forgetting"),
    ('model = "mlp"\ndim = 3\n', "model"),
])
def test_config_errors_name_the_field(config, field):
    with pytest.raises(safehri.ConfigError) as e:
        safehri.Agent(config)
    assert e.value.field == field
    assert field in str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, safehri.Error)


def test_unknown_keys_syntax_errors_missing_files_and_wrong_types():
    with pytest.raises(safehri.ConfigError, match="bogus"):
        safehri.Agent({"safety": {"bogus": 1}})
    with pytest.raises(safehri.ConfigError, match="bogus"):
        safehri.Agent("bogus = 1\n")
    with pytest.raises(safehri.ConfigError, match="line 1"):
        safehri.Agent("dt = = 1\n")
    with pytest.raises(FileNotFoundError, match="nowhere.toml"):
        safehri.Agent("/nowhere.toml")
    with pytest.raises(FileNotFoundError):
        safehri.Agent(pathlib.Path("/nowhere/config.json"))
    with pytest.raises(TypeError, match="config must be"):
        safehri.Agent(3)


@pytest.mark.parametrize("bad, field", [
    (dict(robot=np.array([0.0, np.nan, 0.0, 0.0])), "robot[1]"),
    (dict(robot_goal=np.array([np.inf, 0.0])), "robot_goal[0]"),
    (dict(humans=np.array([[2.0, 0.0, np.nan, 0.0]])), "humans[0, 2]"),
    (dict(human_goals=np.array([[0.0, 1e300]])), "human_goals[0, 1]"),
    (dict(humans=np.zeros((2, 4))), "humans"),
    (dict(robot=np.zeros(3)), "robot"),
    (dict(robot_goal="here"), "robot_goal"),
])
def test_bad_input_is_refused_by_name_and_the_agent_stays_usable(bad, field):
    agent, twin = safehri.Agent(), safehri.Agent()
    for k in range(5):
        step_crossing(agent, k)
        step_crossing(twin, k)
    robot, goal, human, human_goal = crossing(5)
    args = dict(robot=robot, robot_goal=goal, humans=human[None], human_goals=human_goal[None])
    args.update(bad)
    with pytest.raises(safehri.InputError) as e:
        agent.step(**args)
    assert e.value.field == field, str(e.value)
    assert isinstance(e.value, ValueError)
    # Nothing changed: the next steps are those of the twin that never saw the bad input.
    for k in range(5, 10):
        same_output(step_crossing(agent, k), step_crossing(twin, k))


def test_a_crowd_of_another_size_names_the_humans_setting():
    agent = safehri.Agent()  # humans = 1
    robot, goal, human, human_goal = crossing(0)
    five = np.tile(human, (5, 1))
    with pytest.raises(safehri.InputError) as e:
        agent.step(robot, goal, five, np.tile(human_goal, (5, 1)))
    assert e.value.field == "humans"
    assert "`humans` = 1" in str(e.value) and '{"humans": 5}' in str(e.value), str(e.value)
    # With the setting, the same call steps.
    crowd = safehri.Agent({"humans": 5})
    out = crowd.step(robot, goal, five, np.tile(human_goal, (5, 1)))
    assert np.isfinite(out.u).all()
    # A wrong width is not a crowd question: no advice about `humans`.
    with pytest.raises(safehri.InputError) as e:
        agent.step(robot, goal, human[None, :3], human_goal[None])
    assert "guards" not in str(e.value), str(e.value)


def test_the_external_strategy_needs_u_ref():
    agent = safehri.Agent({"explore": {"strategy": "external"}})
    robot, goal, human, human_goal = crossing(0)
    with pytest.raises(safehri.InputError) as e:
        agent.step(robot, goal, human[None], human_goal[None])
    assert e.value.field == "u_ref"
    out = agent.step(robot, goal, human[None], human_goal[None], u_ref=np.array([0.5, -0.25]))
    np.testing.assert_array_equal(out.reference, [0.5, -0.25])


def test_any_array_like_is_accepted_with_the_same_result():
    a, b = safehri.Agent(), safehri.Agent()
    robot, goal, human, human_goal = crossing(3)
    ref = a.step(robot, goal, human[None], human_goal[None])
    # Lists, float32 and strided (non-contiguous) views, and a single person as a 1-D row.
    strided = np.zeros((4, 3))
    strided[:, 1] = robot
    out = b.step(strided[:, 1], goal.tolist(), human.tolist(), [human_goal.tolist()])
    same_output(ref, out)
    f32 = safehri.Agent().step(robot.astype(np.float32), goal, human[None], human_goal[None])
    np.testing.assert_allclose(f32.u, ref.u, atol=1e-5)


def test_several_people_one_row_each():
    agent = safehri.Agent({"humans": 3})
    robot, goal, _, _ = crossing(0)
    humans = np.array([[2.0, 0.0, 0.0, 0.0], [0.0, 3.0, 0.0, -1.0], [-6.0, 5.0, 0.0, 0.0]])
    goals = np.array([[-5.0, 0.0], [0.0, -5.0], [5.0, 5.0]])
    out = agent.step(robot, goal, humans, goals)
    d = out.per_person("distance")
    np.testing.assert_allclose(d, np.linalg.norm(humans[:, :2] - robot[:2], axis=1))
    assert out.distance == d.min() and out.phi == out.per_person("phi").max()
    assert out.per_person("human_pred").shape == (3, 4)
    assert out.per_person("human_cov").shape == (3, 4, 4)
    assert len(out.humans) == 3 and out.human(2)["distance"] == d[2]
    with pytest.raises(IndexError):
        out.human(3)
    agent.reset_human(1)
    with pytest.raises(safehri.InputError):
        agent.reset_human(3)


def test_an_absent_person_may_be_nan_is_not_guarded_and_reports_infinite_distance():
    two, one = safehri.Agent({"humans": 2}), safehri.Agent()
    nobody = np.full(4, np.nan)
    intervened = False
    for k in range(40):
        robot, goal, human, human_goal = crossing(k)
        humans = np.stack([human, nobody])
        goals = np.array([human_goal, [np.nan, np.inf]])
        a = two.step(robot, goal, humans, goals, present=[True, False])
        b = one.step(robot, goal, human[None], human_goal[None])
        # Slot 1 is not read: the step is the one-person agent's.
        np.testing.assert_array_equal(a.u, b.u)
        assert (a.phi, a.distance, a.steps) == (b.phi, b.distance, b.steps)
        assert a.per_person("distance")[1] == np.inf
        assert a.human(1)["phi"] == -np.inf
        assert a.per_person("distance")[0] == b.distance
        intervened |= b.intervention
    assert intervened, "the scene makes the monitor act"
    # Nobody present (a numpy bool array works too): phi = -inf, distance = inf.
    out = two.step(robot, goal, np.full((2, 4), np.nan), np.full((2, 2), np.nan),
                   present=np.array([False, False]))
    assert (out.phi, out.distance) == (-np.inf, np.inf)
    assert not out.intervention


def test_a_slot_taken_again_starts_from_the_prior():
    agent, fresh = safehri.Agent({"humans": 2}), safehri.Agent({"humans": 2})
    other = np.array([0.5, 3.0, 0.1, -0.6])
    for k in range(30):
        robot, goal, human, human_goal = crossing(k)
        agent.step(robot, goal, np.stack([human, other + 0.1 * k * np.array([0, -0.6, 0, 0])]),
                   np.array([human_goal, [0.0, -6.0]]))
    state = agent.to_bytes()
    robot, goal, human, human_goal = crossing(30)
    rows, goals = np.stack([human, np.full(4, np.nan)]), np.array([human_goal, [np.nan] * 2])
    # Empty for one step, then someone else: what the slot learned is gone. A copy restored
    # from before that step, kept present, remembers (so the comparison can tell).
    agent.step(robot, goal, rows, goals, present=[True, False])
    remembering = safehri.Agent.from_bytes(state)
    # Close to where the last person was (a jump beyond estimator.jump_distance would restart
    # the remembering copy too).
    newcomer = np.array([0.6, 1.1, 0.0, -0.4])
    robot, goal, human, human_goal = crossing(31)
    rows, goals = np.stack([human, newcomer]), np.array([human_goal, [-1.0, -6.0]])
    a = agent.step(robot, goal, rows, goals, present=(True, True))
    f = fresh.step(robot, goal, rows, goals)
    r = remembering.step(robot, goal, rows, goals)
    for name in ("human_pred", "human_cov", "theta_uncertainty"):
        np.testing.assert_array_equal(a.human(1)[name], f.human(1)[name], err_msg=name)
    assert not np.array_equal(r.human(1)["human_pred"], f.human(1)["human_pred"])
    assert np.isfinite(a.human(1)["distance"])


@pytest.mark.parametrize("present, field, says", [
    ([True, True], "humans[1, 0]", "finite"),   # present with NaN: refused, naming the person
    ([True], "present", "expected 2 values"),
    ([True, False, True], "present", "expected 2 values"),
    ([True, "no"], "present[1]", "bool"),
    (3, "present", "sequence"),
])
def test_bad_presence_and_a_present_nan_are_refused_and_the_agent_stays_usable(present, field, says):
    agent, twin = safehri.Agent({"humans": 2}), safehri.Agent({"humans": 2})
    robot, goal, human, human_goal = crossing(0)
    rows, goals = np.stack([human, np.full(4, np.nan)]), np.array([human_goal, [0.0, 0.0]])
    with pytest.raises(safehri.InputError) as e:
        agent.step(robot, goal, rows, goals, present=present)
    assert e.value.field == field and says in str(e.value), str(e.value)
    for k in range(5):
        robot, goal, human, human_goal = crossing(k)
        rows = np.stack([human, [0.0, 4.0, 0.0, -0.5]])
        goals = np.array([human_goal, [0.0, -6.0]])
        same_output(agent.step(robot, goal, rows, goals, present=[True, True]),
                    twin.step(robot, goal, rows, goals))


def test_max_humans_people_step_and_one_more_is_refused_naming_the_limit():
    assert safehri.MAX_HUMANS == 128
    agent = safehri.Agent({"humans": safehri.MAX_HUMANS})
    assert agent.humans == 128
    x = np.linspace(-20.0, 20.0, 128)
    humans = np.stack([x, np.full(128, 4.0), np.zeros(128), np.full(128, -0.3)], axis=1)
    goals = np.stack([x, np.full(128, -6.0)], axis=1)
    present = [k % 3 != 0 for k in range(128)]
    humans[0::3] = np.nan
    robot, goal, _, _ = crossing(0)
    for _ in range(3):
        out = agent.step(robot, goal, humans, goals, present=present)
    d = out.per_person("distance")
    assert d.shape == (128,) and np.all(np.isinf(d[0::3])) and np.all(np.isfinite(d[1::3]))
    assert out.distance == d.min()
    with pytest.raises(safehri.ConfigError) as e:
        safehri.Agent({"humans": safehri.MAX_HUMANS + 1})
    assert e.value.field == "humans" and "128" in str(e.value), str(e.value)


NOMINAL_PAIR = {"humans": 2, "estimator": {"initial": {"scaled": 1.0}}}


def test_an_unknown_goal_is_not_read_and_predicts_as_the_goal_where_the_person_stands():
    # The nominal model as the prior, so that a goal pulls from the first step on.
    unknown, here, far = (safehri.Agent(NOMINAL_PAIR) for _ in range(3))
    differs = 0
    for k in range(40):
        robot, goal, human, human_goal = crossing(k)
        other = np.array([1.5 - 0.04 * k, 3.0 - 0.06 * k, -0.4, -0.6])
        humans = np.stack([human, other])
        a = unknown.step(robot, goal, humans, np.array([human_goal, [np.nan, np.inf]]),
                         goal_known=[True, False])
        b = here.step(robot, goal, humans, np.array([human_goal, other[:2]]))
        c = far.step(robot, goal, humans, np.array([human_goal, [-9.0, -9.0]]))
        same_output(a, b)
        for name in ("human_pred", "human_cov", "theta_uncertainty", "prediction_error"):
            np.testing.assert_array_equal(a.human(1)[name], b.human(1)[name], err_msg=name)
        differs += not np.array_equal(a.human(1)["human_pred"], c.human(1)["human_pred"])
    assert differs > 30, f"a far goal pulls the prediction ({differs} of 40 steps)"
    assert unknown.to_bytes() == here.to_bytes(), "the same models learned"
    # A numpy bool array works too, and goal_known with present: an absent slot is not read.
    out = unknown.step(robot, goal, np.stack([human, np.full(4, np.nan)]),
                       np.full((2, 2), np.nan), present=[True, False],
                       goal_known=np.array([False, False]))
    assert np.isfinite(out.u).all() and out.per_person("distance")[1] == np.inf


@pytest.mark.parametrize("goal_known, field, says", [
    ([True, True], "human_goals[1, 0]", "finite"),  # known with NaN: refused, naming the goal
    ([True], "goal_known", "expected 2 values"),
    ([True, False, True], "goal_known", "expected 2 values"),
    ([True, "no"], "goal_known[1]", "bool"),
    (3, "goal_known", "sequence"),
])
def test_bad_goal_known_and_a_known_nan_goal_are_refused_and_the_agent_stays_usable(
        goal_known, field, says):
    agent, twin = safehri.Agent({"humans": 2}), safehri.Agent({"humans": 2})
    robot, goal, human, human_goal = crossing(0)
    rows = np.stack([human, [0.0, 4.0, 0.0, -0.5]])
    goals = np.array([human_goal, [np.nan, 0.0]])
    with pytest.raises(safehri.InputError) as e:
        agent.step(robot, goal, rows, goals, goal_known=goal_known)
    assert e.value.field == field and says in str(e.value), str(e.value)
    for k in range(5):
        robot, goal, human, human_goal = crossing(k)
        rows = np.stack([human, [0.0, 4.0, 0.0, -0.5]])
        goals = np.array([human_goal, [0.0, -6.0]])
        same_output(agent.step(robot, goal, rows, goals, goal_known=[True, True]),
                    twin.step(robot, goal, rows, goals))


def test_an_unknown_goal_does_not_excuse_a_nan_state():
    agent = safehri.Agent({"humans": 2})
    robot, goal, human, human_goal = crossing(0)
    rows = np.stack([human, [0.0, np.nan, 0.0, -0.5]])
    with pytest.raises(safehri.InputError) as e:
        agent.step(robot, goal, rows, np.array([human_goal, [np.nan] * 2]),
                   goal_known=[True, False])
    assert e.value.field == "humans[1, 1]", str(e.value)


@pytest.mark.parametrize("strategy", ["risk_neutral", "risk_seeking"])
def test_pickle_and_bytes_round_trips_give_identical_next_steps(strategy):
    agent = safehri.Agent({"explore": {"strategy": strategy}, "seed": 7})
    for k in range(20):
        step_crossing(agent, k)
    clones = [pickle.loads(pickle.dumps(agent)), copy.deepcopy(agent),
              safehri.Agent.from_bytes(agent.to_bytes())]
    for k in range(20, 40):
        ref = step_crossing(agent, k)
        for c in clones:
            same_output(ref, step_crossing(c, k))
    assert clones[0].to_bytes() == agent.to_bytes()
    with pytest.raises(safehri.StateError):
        safehri.Agent.from_bytes(b"nope")
    with pytest.raises(safehri.StateError):
        safehri.Agent.from_bytes(agent.to_bytes()[:-3])


def test_reset_and_switches():
    agent = safehri.Agent()
    first = step_crossing(agent, 0)
    step_crossing(agent, 1)
    agent.reset()
    same_output(first, step_crossing(agent, 0))
    agent.set_strategy("risk_averse")
    assert agent.config["explore"]["strategy"] == "risk_averse"
    with pytest.raises(safehri.ConfigError) as e:
        agent.set_strategy("brave")
    assert e.value.field == "explore.strategy"
    agent.set_safety_enabled(False)
    assert agent.config["safety"]["enabled"] is False


def test_version_is_the_crates():
    cargo = (ROOT / "Cargo.toml").read_text()
    crate = re.search(r'^version = "([^"]+)"', cargo, re.M).group(1)
    assert safehri.__version__ == crate
    # The wheel's own version (python/Cargo.toml) follows the core's.
    assert importlib.metadata.version("safehri") == safehri.__version__


def test_the_shipped_fmu_loads_in_fmpy(fmu):
    from fmpy import read_model_description

    assert fmu.is_file() and fmu.name == "SafeHri.fmu"
    md = read_model_description(str(fmu))
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == "SafeHri"
    ref = FmuAgent(fmu)
    try:
        out = ref.step(*crossing(0))
    finally:
        ref.close()
    assert out["u.x"] == pytest.approx(step_crossing(safehri.Agent(), 0).u[0], rel=1e-12)


def test_the_package_ships_both_fmus_and_refuses_other_versions(fmu):
    from fmpy import read_model_description

    three = safehri.fmu_path(3)
    assert three.parent == fmu.parent and three.name == "SafeHri3.fmu"
    md = read_model_description(str(three))
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == "SafeHri3"
    assert safehri.fmu_path(2) == fmu
    with pytest.raises(ValueError, match="2 or 3"):
        safehri.fmu_path(1)


def test_the_type_stubs_ship_and_cover_the_native_module():
    # The wheel carries _native.pyi and py.typed; every public name of the native module (and
    # of its classes) has a stub, and every stub a name.
    import ast
    import pathlib

    from safehri import _native

    here = pathlib.Path(safehri.__file__).parent
    assert (here / "py.typed").is_file()
    tree = ast.parse((here / "_native.pyi").read_text())

    def names(body):
        out = set()
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                out.add(node.name)
            elif isinstance(node, ast.AnnAssign):
                out.add(node.target.id)
        return out

    helpers = {"ArrayLike", "ConfigLike"}  # type aliases of the stub itself
    public = {n for n in dir(_native) if not n.startswith("_")} | {"__version__"}
    assert names(tree.body) - helpers == public
    classes = {node.name: node for node in tree.body if isinstance(node, ast.ClassDef)}
    for cls in (_native.Agent, _native.StepResult, _native.Recording):
        stubbed = names(classes[cls.__name__].body)
        assert {n for n in dir(cls) if not n.startswith("_")} <= stubbed, cls.__name__
