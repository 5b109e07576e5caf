"""Tendon networks against MuJoCo (models written here as XML strings).

Sign convention under test (module docstring of handdyn.tendons): handdyn's h is the actuator-end displacement,
minus the routed length MuJoCo reports as ``ten_length``; so ``ten_J = -P^T``, and a pulling tension f is the
MuJoCo tendon force -f, whose joint torque ``ten_J^T (-f)`` is P f. A MuJoCo fixed tendon whose coefficients are
the pulley radii measures the extension itself instead: then ``ten_J = P^T`` and tension f is the force +f.
"""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd

mujoco = pytest.importorskip("mujoco")


def _chain_xml(lengths, masses, inertias, body_extra="", tendons="", actuators="", gravity="0 -9.81 0"):
    """A planar chain like hd.planar_chain: hinges about z at the link roots, links along x, centres of mass at
    the middle of the links with the same rotational inertia about every axis."""
    body = ""
    close = ""
    for i, (L, m, I) in enumerate(zip(lengths, masses, inertias)):
        pos = "0 0 0" if i == 0 else f"{lengths[i - 1]} 0 0"
        body += (
            f'<body name="l{i + 1}" pos="{pos}"><joint name="j{i + 1}" type="hinge" axis="0 0 1"/>'
            f'<inertial pos="{L / 2} 0 0" mass="{m}" diaginertia="{I} {I} {I}"/>'
            f'<geom type="capsule" fromto="0 0 0 {L} 0 0" size="0.002" contype="0" conaffinity="0"/>'
            f"{body_extra if i == 0 else ''}"
        )
        close += "</body>"
    return (
        f'<mujoco><option gravity="{gravity}" integrator="RK4"/><worldbody>{body}{close}</worldbody>'
        f"<tendon>{tendons}</tendon><actuator>{actuators}</actuator></mujoco>"
    )


def _fixed(radii, sign):
    p, n = radii.shape
    return "".join(
        f'<fixed name="t{i}">'
        + "".join(
            f'<joint joint="j{j + 1}" coef="{float(sign * radii[i, j])!r}"/>' for j in range(n) if radii[i, j] != 0
        )
        + "</fixed>"
        for i in range(p)
    )


def _motors(p):
    return "".join(f'<motor tendon="t{i}" gear="1"/>' for i in range(p))


def _ten_J(model, data):
    """data.ten_J as a dense (ntendon, nv) matrix (MuJoCo 4 stores it sparse, its structure in the model)."""
    if not hasattr(model, "ten_J_rownnz"):  # older MuJoCo: dense
        return np.asarray(data.ten_J).reshape(model.ntendon, model.nv)
    J = np.zeros((model.ntendon, model.nv))
    mujoco.mju_sparse2dense(J, np.asarray(data.ten_J), model.ten_J_rownnz, model.ten_J_rowadr, model.ten_J_colind)
    return J


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_fixed_tendons(rng, sign):
    """sign = -1: MuJoCo's length is the routed length, ten_J = -P^T, and tension f is the MuJoCo force -f.
    sign = +1: MuJoCo's length is the extension h - l, ten_J = P^T, and tension f is the MuJoCo force +f."""
    n, p = 3, 5
    R = rng.uniform(-0.02, 0.02, (p, n))
    R[rng.random((p, n)) < 0.3] = 0.0
    R[0, 0] = 0.01  # keep at least one coefficient per tendon
    R[:, 0] = np.where(np.all(R == 0, axis=1), 0.01, R[:, 0])
    l = rng.uniform(0.1, 0.3, p)
    net = hd.TendonNetwork.from_pulleys(R, l)
    xml = _chain_xml(
        [0.05, 0.04, 0.03], [0.05, 0.03, 0.02], [1e-5, 5e-6, 2e-6], tendons=_fixed(R, sign), actuators=_motors(p)
    )
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for _ in range(10):
        th = rng.uniform(-1.5, 1.5, n)
        f = rng.uniform(0.0, 20.0, p)
        data.qpos[:] = th
        data.ctrl[:] = sign * f
        mujoco.mj_forward(model, data)
        P = hd.coupling_matrix(net, th)
        h = hd.tendons.tendon_extensions(net, th)
        # MuJoCo sums the coefficients in double precision: agreement to rounding.
        np.testing.assert_allclose(data.ten_length, sign * (h - l), rtol=0, atol=1e-15)
        np.testing.assert_allclose(_ten_J(model, data), sign * P.T, rtol=0, atol=1e-16)
        np.testing.assert_allclose(data.qfrc_actuator, hd.tendon_torques(net, th, f), rtol=0, atol=1e-13)


def test_tendon_finger_dynamics_against_mujoco(rng):
    """M ddtheta + C dtheta + N = P f, and the elastic tendons' M ddtheta + C dtheta + N + S = Q e, against
    MuJoCo's forward dynamics (qacc) of the same links, fixed tendons, motors and tendon springs.

    MuJoCo's tendon spring force is -k (L - springlength) along the tendon; with L = l - h (coefficients -r) and
    springlength = -e it is the pull k (e + h(0) - h) of the elastic tendon model, applied as ten_J^T (-f) = P f."""
    fing = hd.systems.elastic_tendon_finger()
    chain, net = fing.chain, fing.network
    R = net.radii
    e = rng.uniform(0.0, 0.01, 4)
    Iz = [m * L**2 / 12 for m, L in zip((0.05, 0.03), (0.05, 0.04))]  # planar_chain's default rods
    springs = "".join(
        f'<fixed name="s{i}" stiffness="{float(net.stiffness[i])!r}" springlength="{float(-e[i])!r}">'
        + "".join(f'<joint joint="j{j + 1}" coef="{float(-R[i, j])!r}"/>' for j in range(2) if R[i, j] != 0)
        + "</fixed>"
        for i in range(4)
    )
    model = mujoco.MjModel.from_xml_string(
        _chain_xml([0.05, 0.04], [0.05, 0.03], Iz, tendons=_fixed(R, -1.0) + springs, actuators=_motors(4))
    )
    data = mujoco.MjData(model)
    for _ in range(8):
        th, dth, f = rng.uniform(-1.2, 1.2, 2), rng.normal(size=2), rng.uniform(0, 10, 4)
        data.qpos[:], data.qvel[:], data.ctrl[:] = th, dth, -f
        mujoco.mj_forward(model, data)
        want = (
            hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f)
            + hd.tendons.elastic_forward_dynamics(chain, net, th, dth, e)
            - hd.forward_dynamics(chain, th, dth, np.zeros(2))
        )  # both inputs at once: the torques add
        # MuJoCo's composite-rigid-body M and RNE bias forces, double precision: ~1e-12 of accelerations ~1e3.
        np.testing.assert_allclose(data.qacc, want, rtol=1e-9, atol=1e-9)


# --- a spatial tendon over sites and wrapping cylinders: the book finger's tendons 1 and 4 -------------------------

A, B, R1, R2, L1 = 0.006, 0.010, 0.008, 0.006, 0.05
C_, S_ = 0.012, 0.010


def _spatial_finger_xml():
    """Tendon "t1": from a guide on the base at (-b, a) straight to a guide on link 1 at (b, a) (a chord clear of
    the joint's guide cylinder of radius a for theta_1 >= 0, wrapping it for theta_1 < 0), along link 1, then
    round the pulley of radius R2 at joint 2 on the +y side to link 2. Tendon "t4": round the pulley of radius R1
    at joint 1 and the pulley of radius R2 at joint 2, both on the -y side."""
    c45, s45 = np.cos(np.pi / 4), np.sin(np.pi / 4)
    return f"""<mujoco><option gravity="0 0 0"/>
<default><geom contype="0" conaffinity="0"/><site size="0.001"/></default>
<worldbody>
 <site name="A0" pos="{-B} {A} 0"/>
 <site name="B0" pos="{-C_} {-R1} 0"/>
 <body name="l1">
  <joint name="j1" type="hinge" axis="0 0 1"/>
  <inertial pos="0.025 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
  <geom name="guide1" type="cylinder" size="{A} 0.002"/>
  <geom name="pul1" type="cylinder" size="{R1} 0.002"/>
  <site name="sideA1" pos="0 {2 * A} 0"/>
  <site name="sideB1" pos="{2 * R1 * c45} {-2 * R1 * s45} 0"/>
  <site name="A1" pos="{B} {A} 0"/>
  <site name="A2" pos="{L1 - C_} {R2} 0"/>
  <site name="B1" pos="{R1} {S_} 0"/>
  <site name="B2" pos="{L1 - C_} {-R2} 0"/>
  <body name="l2" pos="{L1} 0 0">
   <joint name="j2" type="hinge" axis="0 0 1"/>
   <inertial pos="0.02 0 0" mass="0.03" diaginertia="5e-6 5e-6 5e-6"/>
   <geom name="pul2" type="cylinder" size="{R2} 0.002"/>
   <site name="sideA2" pos="{2 * R2 * c45} {2 * R2 * s45} 0"/>
   <site name="sideB2" pos="{2 * R2 * c45} {-2 * R2 * s45} 0"/>
   <site name="A3" pos="{R2} {-S_} 0"/>
   <site name="B3" pos="{R2} {S_} 0"/>
  </body>
 </body>
</worldbody>
<tendon>
 <spatial name="t1"><site site="A0"/><geom geom="guide1" sidesite="sideA1"/><site site="A1"/><site site="A2"/>
  <geom geom="pul2" sidesite="sideA2"/><site site="A3"/></spatial>
 <spatial name="t4"><site site="B0"/><geom geom="pul1" sidesite="sideB1"/><site site="B1"/><site site="B2"/>
  <geom geom="pul2" sidesite="sideB2"/><site site="B3"/></spatial>
</tendon>
<actuator><motor tendon="t1"/><motor tendon="t4"/></actuator>
</mujoco>"""


@pytest.fixture(scope="module")
def spatial():
    model = mujoco.MjModel.from_xml_string(_spatial_finger_xml())
    return model, mujoco.MjData(model)


def _grid():
    # theta_1 up to 1.3 and theta_2 up to 1.2 rad: beyond, tendon 4's wraps exceed half a turn and MuJoCo takes
    # the other way round its pulleys.
    return [(t1, t2) for t1 in np.linspace(0.0, 1.3, 9) for t2 in np.linspace(-0.6, 1.2, 7)]


def test_spatial_tendon_lengths_are_the_printed_extension_functions(spatial):
    """ten_length = printed h_i + const for tendons 1 (the off-axis chord, nonlinear) and 4 (two pulleys), and
    ten_J = dh_i/dtheta: the book's h are routed lengths."""
    model, data = spatial
    fing = hd.systems.planar_tendon_finger(a=A, b=B, R1=R1, R2=R2)
    offsets = []
    for th in _grid():
        data.qpos[:] = th
        mujoco.mj_forward(model, data)
        h = hd.tendons.tendon_extensions(fing.network, th)
        P = hd.coupling_matrix(fing.network, th)
        offsets.append(data.ten_length - h[[0, 3]])
        # MuJoCo's wrapping geometry (tangent points, arcs) in double precision: ~1e-15 m, ~1e-13 on ten_J.
        np.testing.assert_allclose(_ten_J(model, data), P[:, [0, 3]].T, rtol=0, atol=1e-12)
    offsets = np.array(offsets)
    np.testing.assert_allclose(offsets - offsets[0], 0.0, atol=1e-14)


def test_off_axis_tendon_wraps_the_joint_for_negative_theta(spatial):
    """Outside the printed domain (theta_1 < 0) the chord would cut through the joint: MuJoCo wraps it round the
    guide cylinder of radius a, the length is 2b - a theta_1, with the same value and slope at 0."""
    model, data = spatial
    data.qpos[:] = [0.0, 0.0]
    mujoco.mj_forward(model, data)
    L0 = data.ten_length[0]
    for t1 in np.linspace(-0.6, 0.0, 7):
        data.qpos[:] = [t1, 0.0]
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.ten_length[0] - L0, -A * t1, atol=1e-15)
        np.testing.assert_allclose(_ten_J(model, data)[0], [-A, -R2], atol=1e-13)
    fing = hd.systems.planar_tendon_finger(a=A, b=B, R1=R1, R2=R2)
    with pytest.raises(hd.InputError, match=r"outside the domain"):
        hd.coupling_matrix(fing.network, [-0.1, 0.0])


def test_spatial_tendon_pulling_torques(spatial, rng):
    """The physically routed finger (printed_signs=False: h = 2l - printed h): ten_length + h = const,
    ten_J = -P^T, and MuJoCo's pulling force -f gives the joint torques P f."""
    model, data = spatial
    fing = hd.systems.planar_tendon_finger(a=A, b=B, R1=R1, R2=R2, printed_signs=False)
    sums = []
    for th in _grid():
        f = rng.uniform(0, 20, 2)
        data.qpos[:], data.ctrl[:] = th, -f
        mujoco.mj_forward(model, data)
        P = hd.coupling_matrix(fing.network, th)[:, [0, 3]]
        sums.append(data.ten_length + hd.tendons.tendon_extensions(fing.network, th)[[0, 3]])
        np.testing.assert_allclose(_ten_J(model, data), -P.T, rtol=0, atol=1e-12)
        np.testing.assert_allclose(data.qfrc_actuator, P @ f, rtol=0, atol=1e-12)
    sums = np.array(sums)
    np.testing.assert_allclose(sums - sums[0], 0.0, atol=1e-14)
