"""The MuJoCo models under models/: they compile, simulate cleanly, and the ball-balance scene
has the geometry and contact behaviour the lesson relies on."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

MODELS = Path(__file__).resolve().parents[1] / "models"
KINOVA = MODELS / "kinova_gen3"
BALL_BALANCE = KINOVA / "ball_balance.xml"

BALL_RADIUS = 0.02
HOLLOW_BALL_ROLLING = 1.0 / (1.0 + 0.66)  # a / (g sin theta) for I = 0.66 m r^2


def _scene_files():
    """Every MJCF file that is a model on its own (has a worldbody), not an included fragment."""
    return sorted(p for p in MODELS.rglob("*.xml") if "<worldbody" in p.read_text())


def _assert_clean(model, data, what):
    bad = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning)) if data.warning[i].number}
    assert not bad, f"{what}: MuJoCo warnings {bad}"
    for field in ("qpos", "qvel", "qacc", "act"):
        assert np.all(np.isfinite(getattr(data, field))), f"{what}: non-finite {field}"


def test_model_files_found():
    names = {p.relative_to(MODELS).as_posix() for p in _scene_files()}
    assert {"kinova_gen3/gen3.xml", "kinova_gen3/scene.xml", "kinova_gen3/ball_balance.xml"} <= names


@pytest.mark.parametrize("path", _scene_files(), ids=lambda p: p.relative_to(MODELS).as_posix())
def test_model_compiles_and_steps(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # asset paths must not depend on the working directory
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    limited = model.actuator_ctrllimited.astype(bool)
    lo = np.where(limited, lo, -1.0)
    hi = np.where(limited, hi, 1.0)
    starts = [None, *range(model.nkey)]
    steps_per_action = max(1, round(0.01 / model.opt.timestep))
    for key in starts:
        if key is None:
            mujoco.mj_resetData(model, data)
        else:
            mujoco.mj_resetDataKeyframe(model, data, key)
        for i in range(round(1.0 / model.opt.timestep)):
            if model.nu and i % steps_per_action == 0:
                data.ctrl[:] = rng.uniform(lo, hi)
            mujoco.mj_step(model, data)
        _assert_clean(model, data, f"{path.name} from {'default' if key is None else model.key(key).name}")


def test_mesh_assets_small():
    size = sum(p.stat().st_size for p in (KINOVA / "assets").iterdir())
    assert size < 3 * 1024 * 1024, f"assets are {size / 1e6:.2f} MB"
    assert (KINOVA / "LICENSE").read_text().startswith("MIT License")


def test_gen3_chain():
    model = mujoco.MjModel.from_xml_path(str(KINOVA / "gen3.xml"))
    assert model.nu == 0
    assert [model.joint(i).name for i in range(model.njnt)] == [f"joint_{i}" for i in range(1, 8)]
    assert all(model.geom_contype == 0) and all(model.geom_conaffinity == 0)
    # Zero pose is the straight-up "candle": the flange is 1.187 m above the base.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site("end_effector").xpos, [0.0, -0.0249, 1.1874], atol=1e-3)


@pytest.fixture(scope="module")
def ball_model():
    return mujoco.MjModel.from_xml_path(str(BALL_BALANCE))


def test_ball_balance_names(ball_model):
    m = ball_model
    for obj, name in [
        (mujoco.mjtObj.mjOBJ_BODY, "plate"),
        (mujoco.mjtObj.mjOBJ_BODY, "ball"),
        (mujoco.mjtObj.mjOBJ_SITE, "plate_center"),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, "wrist_torque"),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, "hand_torque"),
        (mujoco.mjtObj.mjOBJ_JOINT, "joint_6"),
        (mujoco.mjtObj.mjOBJ_JOINT, "joint_7"),
        (mujoco.mjtObj.mjOBJ_JOINT, "ball_free"),
        (mujoco.mjtObj.mjOBJ_KEY, "nominal"),
    ]:
        assert mujoco.mj_name2id(m, obj, name) >= 0, f"missing {obj.name} {name}"
    assert m.njnt == 3 and m.nu == 2
    assert m.joint("ball_free").type == mujoco.mjtJoint.mjJNT_FREE
    assert [m.actuator(a).trnid[0] for a in ("wrist_torque", "hand_torque")] == [m.joint("joint_6").id, m.joint("joint_7").id]
    assert m.opt.timestep in (0.001, 0.002)
    np.testing.assert_allclose(m.body("ball").mass, 0.0027)
    np.testing.assert_allclose(m.body("plate").mass, 0.2)
    np.testing.assert_allclose(m.geom("ball").size[0], BALL_RADIUS)
    np.testing.assert_allclose(m.geom("plate").size, [0.125, 0.125, 0.0025])


def _nominal(m):
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("nominal").id)
    mujoco.mj_forward(m, d)
    return d


def test_nominal_pose(ball_model):
    m = ball_model
    d = _nominal(m)
    np.testing.assert_allclose(np.rad2deg(d.joint("joint_6").qpos), -65.0, atol=1e-4)
    np.testing.assert_allclose(np.rad2deg(d.joint("joint_7").qpos), -90.0, atol=1e-4)
    normal = d.site("plate_center").xmat.reshape(3, 3)[:, 2]
    assert np.rad2deg(np.arccos(np.clip(normal[2], -1, 1))) < 1.0
    # Joint 7's axis is horizontal and runs through the plate centre line; joint 6's axis is
    # horizontal, perpendicular to it, behind the plate.
    centre = d.site("plate_center").xpos
    a6, a7 = d.joint("joint_6").xaxis, d.joint("joint_7").xaxis
    assert abs(a6[2]) < 1e-3 and abs(a7[2]) < 1e-3 and abs(a6 @ a7) < 1e-3
    r = centre - d.joint("joint_7").xanchor
    assert np.linalg.norm(r - (r @ a7) * a7) < 0.003  # 2.5 mm: the top surface is above the axis
    assert abs((centre - d.joint("joint_6").xanchor) @ a7) > 0.25
    # The ball rests on the plate centre, and the keyframe's ctrl holds the arm still.
    np.testing.assert_allclose(d.body("ball").xpos[:2], centre[:2], atol=1e-4)
    assert d.ncon == 1
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, m.site("plate_center").id)
    ball_weight = np.array([0.0, 0.0, -m.body("ball").mass[0] * 9.81])  # pushes down on the plate
    needed = d.qfrc_bias[:2] - jacp[:, :2].T @ ball_weight  # arm gravity plus the ball's weight
    np.testing.assert_allclose(d.ctrl, needed, atol=2e-3)
    assert 1.0 < d.ctrl[0] < 2.5 and abs(d.ctrl[1]) < 0.05
    assert np.all(np.abs(d.ctrl) < m.actuator_ctrlrange[:, 1])


def _hold(m, d, q0):
    """Hold the arm joints: gravity compensation plus a stiff PD (the motors stay off)."""
    d.ctrl[:] = 0.0
    d.qfrc_applied[:2] = d.qfrc_bias[:2] + 200.0 * (q0 - d.qpos[:2]) - 5.0 * d.qvel[:2]


def _drop_rebound_ratio(m, height):
    d = _nominal(m)
    q0 = d.qpos[:2].copy()
    top = d.site("plate_center").xpos.copy()
    d.joint("ball_free").qpos[:3] = top + [0, 0, BALL_RADIUS + height]
    d.joint("ball_free").qvel[:] = 0
    mujoco.mj_forward(m, d)
    touched = False
    for _ in range(round(1.0 / m.opt.timestep)):
        _hold(m, d, q0)
        mujoco.mj_step(m, d)
        touched |= d.ncon > 0
        vz = d.joint("ball_free").qvel[2]
        if touched and d.ncon == 0 and vz <= 0:  # first apex after the bounce
            gap = d.body("ball").xpos[2] - BALL_RADIUS - d.site("plate_center").xpos[2]
            _assert_clean(m, d, "rebound")
            return gap / height
    pytest.fail("the ball did not rebound")


def test_rebound_ratio(ball_model):
    ratio = _drop_rebound_ratio(ball_model, 0.1)
    assert 0.79 - 0.08 < ratio < 0.79 + 0.08, ratio


@pytest.mark.parametrize("joint", ["joint_6", "joint_7"])
def test_ball_rolls_on_tilted_plate(ball_model, joint):
    m = ball_model
    d = _nominal(m)
    tilt = np.deg2rad(5.0)
    d.joint(joint).qpos[0] += tilt
    mujoco.mj_forward(m, d)
    q0 = d.qpos[:2].copy()
    site = d.site("plate_center")
    normal = site.xmat.reshape(3, 3)[:, 2]
    d.joint("ball_free").qpos[:3] = site.xpos + (BALL_RADIUS - 1.2e-5) * normal
    mujoco.mj_forward(m, d)
    start = d.body("ball").xpos.copy()
    t, s = [], []
    for _ in range(round(0.3 / m.opt.timestep)):
        _hold(m, d, q0)
        mujoco.mj_step(m, d)
        t.append(d.time)
        s.append(np.linalg.norm(d.body("ball").xpos - start))
    _assert_clean(m, d, "rolling")
    t, s = np.array(t), np.array(s)
    late = t > 0.05
    accel = 2.0 * np.polyfit(t[late], s[late], 2)[0]
    ratio = accel / (9.81 * np.sin(tilt))
    assert abs(ratio - HOLLOW_BALL_ROLLING) < 0.03, ratio  # rolls (0.60), does not slide or stick
