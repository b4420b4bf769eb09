"""Controller plugins: loading (module:Class, entry points), validation, parameters, and the
containment of a plugin that raises, returns NaN or overruns (autopilot.laws.contained)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.core import Autopilot
from autopilot.laws.contained import OVERRUN_LIMIT, ContainedController
from autopilot.laws.controllers import plugins, registry
from autopilot.laws.controllers.registry import PluginError
from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.param_table import make_param_store
from gcs_tools.runners.inprocess import run_scenario
from sitl_common.params import ParamError, ParamSpec
from sitl_common.vehicle_config import load_vehicle

TEMPLATE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "my_controller"
sys.path.insert(0, str(TEMPLATE))
from my_controller.pd import PdController  # noqa: E402

HOVER = """name: plugin-hover
duration_s: {duration}
initial: {{position_ned: [0.0, 0.0, -1.0]}}
trajectory: {{type: hold, position_ned: [0.0, 0.0, -1.0], yaw_rad: 0.0}}
environment: {{ground: true}}
actuator: motors
"""


class Boom(PdController):
    name, ctrl_type = "boom", 101
    PARAMS = ()

    def update(self, state, trajectory):
        if state.t_s >= 0.5:
            raise ZeroDivisionError("secret text of the plugin")
        return super().update(state, trajectory)


class NanPd(PdController):
    name, ctrl_type = "nan-pd", 102
    PARAMS = ()

    def update(self, state, trajectory):
        out = super().update(state, trajectory)
        return out._replace(thrust_n=math.nan) if state.t_s >= 0.5 else out


@pytest.fixture(autouse=True)
def clean_registry():
    yield
    for cls in registry.controllers():
        registry.uninstall(cls)


def hover(tmp_path, duration=5.0):
    p = tmp_path / "hover.yaml"
    p.write_text(HOVER.format(duration=duration))
    return p


def state(t_s):
    return VehicleState(t_s, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


def test_module_class_form_installs_the_template_and_its_params_are_mavlink_params():
    assert plugins.resolve("my_controller.pd:PdController") == "my-pd"
    store = make_param_store({"CTRL_TYPE": 100, "MYPD_KP": 6.0})
    assert store["MYPD_KP"] == 6.0 and store.spec("MYPD_KR").max == 500.0
    with pytest.raises(ParamError, match="MYPD_KP"):
        make_param_store({"MYPD_KP": 51.0})  # outside the declared range
    ap = Autopilot(load_vehicle(), store, warm_up=False)
    assert isinstance(ap.stack.controller, ContainedController) and ap.stack.controller.kp == 6.0
    assert ap.set_param("MYPD_KD", -1.0) is not None and ap.params["MYPD_KD"] == 2.8
    assert ap.set_param("MYPD_KD", 3.5) is None and ap.stack.controller.inner.kd == 3.5


def test_collisions_and_bad_classes_are_refused_naming_both():
    registry.install(PdController, "my_controller.pd:PdController")
    same_code = type("Other", (PdController,), {"name": "other", "PARAMS": ()})
    with pytest.raises(
        PluginError, match=r"other .*and my-pd \(my_controller.pd:PdController\) share the CTRL_TYPE 100"
    ):
        registry.install(same_code, "x:Other")
    same_name = type("Lee2", (PdController,), {"name": "lee", "ctrl_type": 120, "PARAMS": ()})
    with pytest.raises(PluginError, match=r"lee \(x:Lee2\) and lee \(built-in\) share the name 'lee'"):
        registry.install(same_name, "x:Lee2")
    low = type("Low", (PdController,), {"name": "low", "ctrl_type": 7, "PARAMS": ()})
    with pytest.raises(PluginError, match="ctrl_type 7 must be in 100"):
        registry.install(low, "x:Low")
    dup_param = type("Dup", (PdController,), {"name": "dup", "ctrl_type": 121})  # inherits MYPD_* params
    with pytest.raises(PluginError, match="MYPD_KP, already declared by my-pd"):
        registry.install(dup_param, "x:Dup")
    with pytest.raises(PluginError, match="not a subclass"):
        registry.install(dict, "x:dict")
    mass = type(
        "Mass",
        (PdController,),
        {"name": "mass", "ctrl_type": 122, "PARAMS": (ParamSpec("CTRL_MASS", 1, 0, 2, "kg", "x"),)},
    )
    registry.install(mass, "x:Mass")
    with pytest.raises(PluginError, match="mass .*CTRL_MASS, already an autopilot parameter"):
        make_param_store()
    with pytest.raises(PluginError, match="cannot import no_such_module"):
        plugins.resolve("no_such_module:X")
    assert [c.name for c in registry.controllers()][:4] == list(registry.CONTROLLER_NAMES)


def test_entry_point_group_is_read(tmp_path, monkeypatch):
    dist = tmp_path / "my_controller-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-controller\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text(f"[{plugins.ENTRY_POINT_GROUP}]\nmy-pd = my_controller.pd:PdController\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert plugins.load_entry_points(force=True) == ("my-pd",)
    assert registry.ctrl_type_of("my-pd") == 100 and "entry point my-pd" in registry.controller_source("my-pd")
    (dist / "entry_points.txt").write_text(f"[{plugins.ENTRY_POINT_GROUP}]\nwrong = my_controller.pd:PdController\n")
    registry.uninstall(PdController)
    with pytest.raises(PluginError, match="entry point's name must be the class's name 'my-pd'"):
        plugins.load_entry_points(force=True)


def test_the_wrapper_holds_the_last_good_output_then_flies_the_fallback():
    model = VehicleModel.of(load_vehicle())
    traj = Trajectory.hold(np.array([0.0, 0.0, -1.0]))
    fallback = registry.make_controller("paper", model, {}, 0.004)
    c = ContainedController(Boom(model, {}, 0.004), fallback)
    good = c.update(state(0.1), traj)
    held = c.update(state(0.6), traj)
    assert held is good and c.fault == "raised ZeroDivisionError" and "secret" not in c.fault
    after = c.update(state(0.7), traj)
    fresh = registry.make_controller("paper", model, {}, 0.004).update(state(0.7), traj)
    assert c.flying is fallback and after.thrust_n == fresh.thrust_n != good.thrust_n


def test_an_overrun_is_a_fault_only_when_it_repeats():
    model = VehicleModel.of(load_vehicle())
    traj = Trajectory.hold(np.array([0.0, 0.0, -1.0]))
    t = [0.0]
    late = [0.001, 0.005, 0.001] + [0.005] * OVERRUN_LIMIT  # one late call, then OVERRUN_LIMIT in a row

    def clock():
        return t[0]

    class Slow(PdController):
        name, ctrl_type, PARAMS = "slow", 103, ()

        def update(self, state, trajectory):
            t[0] += late.pop(0)
            return super().update(state, trajectory)

    c = ContainedController(Slow(model, {}, 0.004), registry.make_controller("paper", model, {}, 0.004), clock)
    for k in range(3 + OVERRUN_LIMIT - 1):
        c.update(state(0.004 * k), traj)
    assert c.fault is None
    c.update(state(0.1), traj)
    assert c.fault.startswith("took longer than the control period")


@pytest.mark.parametrize(("cls", "said"), [(Boom, "raised ZeroDivisionError"), (NanPd, "returned NaN")])
def test_a_failing_plugin_lands_the_vehicle_as_a_failsafe_does(tmp_path, cls, said):
    registry.install(cls)
    log = run_scenario(hover(tmp_path), cls.name, clock=None)
    texts = [text for _, text in log.metadata["failsafes"]]
    assert texts[0] == f"failsafe: controller {cls.name} {said}; landing on paper", texts
    assert "secret" not in " ".join(texts)
    z = log.position_ned_m[:, 2]
    assert np.all(z < 0.05) and z[-1] > -0.1  # came down onto the ground (z = 0), never fell through it
    assert np.all(np.isfinite(log.thrust_n)) and "landed: disarmed" in log.metadata["diverge_reason"]


@pytest.mark.parametrize(
    ("bad", "said"),
    [
        (None, "returned NoneType, not ControlOutput"),
        ("torque", "returned a ControlOutput of wrong shapes"),
        ("text", "returned a non-numeric ControlOutput"),
    ],
)
def test_malformed_outputs_are_faults_and_good_ones_are_normalised(bad, said):
    model = VehicleModel.of(load_vehicle())
    traj = Trajectory.hold(np.array([0.0, 0.0, -1.0]))

    class Odd(PdController):
        name, ctrl_type, PARAMS = "odd", 104, ()

        def update(self, state, trajectory):
            out = super().update(state, trajectory)
            if state.t_s < 0.5:
                return out._replace(torque_frd_nm=list(out.torque_frd_nm))  # a list: flown as an array
            return {None: None, "torque": out._replace(torque_frd_nm=[0.0, 0.0]), "text": out._replace(thrust_n="x")}[
                bad
            ]

    c = ContainedController(Odd(model, {}, 0.004), registry.make_controller("paper", model, {}, 0.004))
    good = c.update(state(0.1), traj)
    assert isinstance(good.torque_frd_nm, np.ndarray) and good.torque_frd_nm.dtype == np.float64 and c.fault is None
    assert c.update(state(0.6), traj) is good and c.fault == said


def test_a_configure_that_raises_refuses_the_param_set_and_the_rollback_does_not_raise():
    class Touchy(PdController):
        name, ctrl_type, PARAMS = "touchy", 105, ()

        def configure(self, params):
            if params.get("NAV_LAND_SPEED", 0.7) != 0.7 and getattr(self, "kp", None) is not None:
                raise KeyError("secret")
            super().configure(params)

    registry.install(Touchy)
    ap = Autopilot(load_vehicle(), make_param_store({"CTRL_TYPE": 105}), warm_up=False)
    old = ap.params["NAV_LAND_SPEED"]
    assert ap.set_param("NAV_LAND_SPEED", 1.0) == "controller touchy: configure raised KeyError"
    assert ap.params["NAV_LAND_SPEED"] == old and ap.stack.controller.fault == "raised KeyError in configure"
    assert ap.set_param("CTRL_TYPE", 105) is None and ap.stack.controller.fault is None  # set again: a new one


def test_a_constructor_that_raises_is_a_value_error_naming_the_plugin():
    class Broken(PdController):
        name, ctrl_type, PARAMS = "broken", 106, ()

        def reset(self):
            raise AttributeError("no")

    registry.install(Broken)
    with pytest.raises(ValueError, match="controller broken: building it raised AttributeError"):
        Autopilot(load_vehicle(), make_param_store({"CTRL_TYPE": 106}), warm_up=False)
    ap = Autopilot(load_vehicle(), make_param_store(), warm_up=False)
    assert "AttributeError" in ap.set_param("CTRL_TYPE", 106) and ap.params["CTRL_TYPE"] == 0
