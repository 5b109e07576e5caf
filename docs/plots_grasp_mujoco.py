"""Runs and plots of docs/tutorial_control_mujoco.md (grasp control on MuJoCo).

    PYTHONPATH=src python docs/plots_grasp_mujoco.py [box] [ball]

writes docs/img/grasp_mujoco_*.png and prints the tables of the tutorial (both parts by default; ``ball``: only
the section on a curved object). The runs are those of tests/mujoco/test_grasp_mujoco.py (same scenes, gains,
trajectory and variants).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import handdyn as hd
from handdyn import hand as H

OUT = Path(__file__).resolve().parent / "img"
SETTLE, T, HOLD = 0.3, 2.0, 0.5
GAINS = dict(Kp=400.0, Kv=40.0)


def scene(name: str, **options: object) -> hd.systems.GraspScene:
    make = hd.systems.planar_box_scene if name == "planar" else hd.systems.trifinger_box_scene
    return make(**options)  # type: ignore


def trajectory(name: str, sc: hd.systems.GraspScene) -> object:
    if name == "planar":
        return hd.object_trajectory(sc.g_po0, T, [0.02, 0.02], np.radians(15))
    return hd.object_trajectory(sc.g_po0, T, [0.0, 0.02, 0.02], np.radians(15), np.ones(3) / np.sqrt(3))


def run(name: str, variant: str) -> hd.mujoco.GraspRun:
    options = dict(solimp=(0.9, 0.95, 0.001, 0.5, 2.0), solref=(0.02, 1.0), impratio=1.0) \
        if variant == "MuJoCo defaults" else {}
    sc = scene(name, **options)
    kw: dict[str, object] = {}
    if variant in ("regulated", "frozen contacts", "MuJoCo defaults"):
        ctrl = sc.controller(margin=0.3, **GAINS)
        kw["update_contacts"] = variant != "frozen contacts"
    elif variant == "margin 0":
        ctrl = sc.controller(margin=0.0, **GAINS)
    elif variant == "f_N = 0":
        ctrl = sc.controller(method="feedback", f_d=np.zeros(sc.hand.m), **GAINS)
        kw["measured_forces"] = False
    else:
        ctrl = sc.controller(method="feedback", squeeze=2.0, alpha=20.0, **GAINS)

        def bias(t: float, theta: np.ndarray, g_po: np.ndarray) -> np.ndarray:
            return H.hand_jacobian(ctrl.hand, theta, g_po).T @ (-0.4 * ctrl.commanded_internal_force)

        kw["torque_bias"] = bias
        kw["measured_forces"] = variant == "method 2"
    return hd.run_grasp(sc.plant, ctrl, trajectory(name, sc), T + HOLD, tips=sc.tips, settle=SETTLE,
                        **kw)  # type: ignore[arg-type]


def main() -> None:
    OUT.mkdir(exist_ok=True)
    names = ["planar", "trifinger"]
    variants = ["regulated", "margin 0", "f_N = 0", "frozen contacts", "method 2", "method 2 open loop"]
    runs = {(n, v): run(n, v) for n in names for v in variants}
    runs[("planar", "MuJoCo defaults")] = run("planar", "MuJoCo defaults")

    print("| scene | run | RMS position (mm) | RMS orientation (°) | max slip (mm) | min MuJoCo cone margin | "
          "max pred − MuJoCo (N) | dropped |")
    print("|---|---|---|---|---|---|---|---|")
    for (n, v), r in runs.items():
        s = r.summary()
        drop = f"at t = {s['drop_time']:.3f} s" if r.dropped else "no"
        if r.after.any():
            print(f"| {n} | {v} | {s['rms_position'] * 1e3:.4f} | {s['rms_orientation_deg']:.4f} | "
                  f"{max(s['max_slip']) * 1e3:.3f} | {s['min_margin']:.4f} | {s['max_force_error']:.2e} | {drop} |")
        else:
            print(f"| {n} | {v} | – | – | – | – | – | {drop} |")
    for n in names:
        r = runs[(n, "method 2")]
        err = np.linalg.norm(r.internal_force - r.internal_command, axis=1)
        print(f"{n}: method 2, |P_N f - f_d| after settling <= {err[r.after].max():.2e} N "
              f"(|f_d| = {np.linalg.norm(r.internal_command[-1]):.3f} N); open loop "
              f"{np.linalg.norm(runs[(n, 'method 2 open loop')].internal_force[-1] - r.internal_command[-1]):.3f} N")
        r = runs[(n, "regulated")]
        print(f"{n}: regulated run {r.seconds:.1f} s wall for {len(r.t)} ticks")

    # 1. tracking errors
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for col, n in enumerate(names):
        for v, style in (("regulated", "-"), ("frozen contacts", "--")):
            r = runs[(n, v)]
            a = r.after
            axes[0, col].semilogy(r.t[a], np.maximum(r.position_error[a] * 1e3, 1e-6), style, label=v)
            axes[1, col].semilogy(r.t[a], np.maximum(np.degrees(r.orientation_error[a]), 1e-6), style, label=v)
        axes[0, col].axhline(0.5, color="k", lw=0.8, ls=":", label="0.5 mm / 0.5°")
        axes[1, col].axhline(0.5, color="k", lw=0.8, ls=":")
        axes[0, col].set_title(f"{runs[(n, 'regulated')].scene}")
        axes[0, col].set_ylabel("position error (mm)")
        axes[1, col].set_ylabel("orientation error (°)")
        axes[1, col].set_xlabel("t (s)")
        axes[0, col].axvspan(T, T + HOLD, color="0.92")
        axes[1, col].axvspan(T, T + HOLD, color="0.92")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    fig.suptitle("Tracking errors on MuJoCo (2 s trajectory, then hold; contacts re-estimated vs frozen)")
    fig.tight_layout()
    fig.savefig(OUT / "grasp_mujoco_tracking.png", dpi=110)
    plt.close(fig)

    # 2. contact forces against their cones
    def cone_parts(f3: np.ndarray, planar: bool) -> tuple[np.ndarray, np.ndarray]:
        if planar:  # lifted frame (tangent, normal, out of plane)
            return np.hypot(f3[..., 0], f3[..., 2]), f3[..., 1]
        return np.hypot(f3[..., 0], f3[..., 1]), f3[..., 2]

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for col, n in enumerate(names):
        planar = n == "planar"
        r, bad = runs[(n, "regulated")], runs[(n, "margin 0")]
        a = r.after
        ax = axes[0, col]
        for i in range(len(r.mu)):
            ft, fn = cone_parts(r.f_mujoco_3d[a, i], planar)
            o, e = r.row_offsets[i], r.row_offsets[i + 1]
            fp = np.zeros((a.sum(), 3))
            fp[:, : e - o] = r.f_predicted[a, o:e]
            ft_p, fn_p = cone_parts(fp, planar)
            ax.plot(r.t[a], ft / (r.mu[i] * fn), color=f"C{i}", label=f"contact {i}, MuJoCo")
            ax.plot(r.t[a], ft_p / (r.mu[i] * fn_p), "k:", lw=1.2, label="predicted" if i == 0 else None)
            ab = bad.after
            ft_b, fn_b = cone_parts(bad.f_mujoco_3d[ab, i], planar)
            with np.errstate(divide="ignore", invalid="ignore"):
                ax.plot(bad.t[ab], np.where(fn_b > 0, ft_b / (bad.mu[i] * fn_b), np.nan), color=f"C{i}", lw=0.8,
                        alpha=0.45, label="margin 0 run" if i == 0 else None)
        ax.axhline(1.0, color="r", ls="--", lw=1, label="cone boundary")
        ax.axhline(0.7, color="m", ls="-.", lw=1, label="commanded margin 0.3")
        ax.set_ylim(0.0, 1.3)
        ax.set_ylabel("‖f_t‖ / (μ f_n)")
        ax.set_title(r.scene, fontsize=10)
        ax.legend(fontsize=7, loc="lower left")
        ax = axes[1, col]
        for i in range(len(r.mu)):
            ft, fn = cone_parts(r.f_mujoco_3d[a, i], planar)
            ax.plot(r.t[a], fn, color=f"C{i}", label=f"f_n, contact {i}")
            ax.plot(r.t[a], ft, color=f"C{i}", ls="--", label=f"‖f_t‖, contact {i}")
        ax.set_ylabel("MuJoCo's contact force (N)")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle("Contact forces against their friction cones (regulated runs, margin 0.3; faint: margin 0)")
    fig.tight_layout()
    fig.savefig(OUT / "grasp_mujoco_forces.png", dpi=110)
    plt.close(fig)

    # 3. slip
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for col, n in enumerate(names):
        ax = axes[col]
        vs = ["regulated", "margin 0"] + (["MuJoCo defaults"] if n == "planar" else [])
        for v, color in zip(vs, ["C0", "C3", "C2"]):
            r = runs[(n, v)]
            a = r.after
            for i in range(r.slip.shape[1]):
                ax.semilogy(r.t[a], np.maximum(r.slip[a, i] * 1e3, 1e-4), color=color, lw=1,
                            label=v if i == 0 else None)
        ax.axhline(1.0, color="k", ls=":", lw=0.8, label="1 mm")
        ax.set_title(runs[(n, "regulated")].scene, fontsize=10)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("accumulated slip ∫‖v_t‖dt (mm)")
        ax.legend(fontsize=8)
    fig.suptitle("Slip at each contact (one line per contact)")
    fig.tight_layout()
    fig.savefig(OUT / "grasp_mujoco_slip.png", dpi=110)
    plt.close(fig)

    # 4. method 2
    fig, ax = plt.subplots(figsize=(7, 4))
    for n, color in zip(names, ["C0", "C1"]):
        for v, style in (("method 2", "-"), ("method 2 open loop", "--")):
            r = runs[(n, v)]
            err = np.linalg.norm(r.internal_force - r.internal_command, axis=1)
            ax.semilogy(r.t, np.maximum(err, 1e-6), style, color=color, label=f"{n}, {v}")
    ax.set_xlabel("t (s) (settling from −0.3 s)")
    ax.set_ylabel("‖P_N f_MuJoCo − f_d‖ (N)")
    ax.set_title("Method 2: integral force feedback against a 40 % squeeze loss (α = 20/s)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "grasp_mujoco_method2.png", dpi=110)
    plt.close(fig)


def ball_run(name: str, margin: float, update: bool, lift_only: bool = False, box: bool = False) -> hd.mujoco.GraspRun:
    if box:
        sc = hd.systems.planar_box_scene()
    else:
        sc = hd.systems.planar_ball_scene() if name == "planar" else hd.systems.trifinger_ball_scene()
    traj = hd.object_trajectory(sc.g_po0, T, [0.0, 0.02], 0.0) if lift_only else trajectory(name, sc)
    ctrl = sc.controller(margin=margin, squeeze=0.0, **GAINS)
    return hd.run_grasp(sc.plant, ctrl, traj, T + HOLD, tips=sc.tips, settle=SETTLE,  # type: ignore[arg-type]
                        update_contacts=update)


def normal_turn(r: hd.mujoco.GraspRun) -> np.ndarray:
    u = r.contact_points / np.linalg.norm(r.contact_points, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.einsum("tki,ki->tk", u, u[0]), -1.0, 1.0)))


def lean(r: hd.mujoco.GraspRun, sc: hd.systems.GraspScene) -> tuple[np.ndarray, np.ndarray]:
    """(T, k) angles (deg) of MuJoCo's and of the frozen controller's predicted forces from the true normals
    (planar runs)."""
    P = r.contact_points[..., :2]
    n = -P / np.linalg.norm(P, axis=-1, keepdims=True)  # true inward normals, object frame
    R = r.g_po[:, :2, :2]
    n_w = np.einsum("tij,tkj->tki", R, n)
    R_oc = np.array([c.g_oc[:2, :2] for c in sc.hand.contacts])
    k = len(R_oc)
    fp = r.f_predicted.reshape(len(r.t), k, 2)
    f_pred = np.einsum("tij,kjl,tkl->tki", R, R_oc, fp)
    x_w = np.stack([n_w[..., 1], -n_w[..., 0]], axis=-1)  # true tangent (frame x axis)
    fm = r.f_mujoco.reshape(len(r.t), k, 2)
    f_mj = fm[..., :1] * x_w + fm[..., 1:] * n_w

    def angle(f: np.ndarray) -> np.ndarray:
        c = np.einsum("tki,tki->tk", f, n_w) / np.maximum(np.linalg.norm(f, axis=-1), 1e-300)
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))

    return angle(f_mj), angle(f_pred)


def ball() -> None:
    OUT.mkdir(exist_ok=True)
    runs = {
        ("planar", "re-estimated, margin 0.3"): ball_run("planar", 0.3, True),
        ("planar", "frozen, margin 0.3"): ball_run("planar", 0.3, False),
        ("planar", "frozen, margin 0.2"): ball_run("planar", 0.2, False),
        ("planar", "re-estimated, margin 0.1"): ball_run("planar", 0.1, True),
        ("planar", "frozen, margin 0.1"): ball_run("planar", 0.1, False),
        ("planar", "lift only, frozen, margin 0.3"): ball_run("planar", 0.3, False, lift_only=True),
        ("planar box", "lift only, frozen, margin 0.3"): ball_run("planar", 0.3, False, lift_only=True, box=True),
        ("trifinger", "re-estimated, margin 0.3"): ball_run("trifinger", 0.3, True),
        ("trifinger", "frozen, margin 0.3"): ball_run("trifinger", 0.3, False),
        ("trifinger", "frozen, margin 0.1"): ball_run("trifinger", 0.1, False),
    }
    print("| scene | run | RMS position (mm) | RMS orientation (°) | max slip (mm) | min MuJoCo cone margin | "
          "normals turned (°) | dropped |")
    print("|---|---|---|---|---|---|---|---|")
    for (n, v), r in runs.items():
        s = r.summary()
        drop = f"at t = {s['drop_time']:.2f} s" if r.dropped else "no"
        turn = np.round(normal_turn(r).max(axis=0), 1) if "box" not in n else "0"
        mm = np.where(np.isnan(r.margin_mujoco), -np.inf, r.margin_mujoco).min(axis=1)
        onset = r.t[(r.t >= 0) & (mm < 0)]
        extra = f" (first outside its cone at t = {onset[0]:.2f} s)" if onset.size else ""
        print(f"| {n} | {v} | {s['rms_position'] * 1e3:.3f} | {s['rms_orientation_deg']:.3f} | "
              f"{max(s['max_slip']) * 1e3:.3f} | {s['min_margin']:.3f}{extra} | {turn} | {drop} |")

    sc = hd.systems.planar_ball_scene()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    # (a) the law
    ax = axes[0]
    r, b = runs[("planar", "lift only, frozen, margin 0.3")], runs[("planar box", "lift only, frozen, margin 0.3")]
    a = r.after
    d = np.radians(normal_turn(r)[:, 0])
    ax.plot(r.t[a], r.margin_mujoco[a, 0], "C0", label="ball, MuJoCo (both contacts)")
    ax.plot(r.t[a], 1 - np.tan(np.arctan(0.7) + d[a]), "k:", label="1 − tan(atan 0.7 + δ)")
    ax.plot(b.t[b.after], b.margin_mujoco[b.after, 0], "C1", label="box, MuJoCo")
    ax.axhline(0.3, color="m", ls="-.", lw=1, label="commanded margin 0.3")
    ax.set_ylim(0.15, 0.32)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("cone margin 1 − ‖f_t‖/(μ f_n)")
    tw = ax.twinx()
    tw.plot(r.t[a], np.degrees(d[a]), "C2--", lw=1)
    tw.set_ylabel("δ: frozen normal off the true one (°)", color="C2")
    ax.set_title("2 cm lift, contacts frozen: the ball's normals tilt by δ", fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    # (b) margins with the default margin 0.1
    ax = axes[1]
    rf = runs[("planar", "frozen, margin 0.1")]
    mm = np.where(np.isnan(rf.margin_mujoco), -np.inf, rf.margin_mujoco).min(axis=1)
    onset = float(rf.t[(rf.t >= 0) & (mm < 0)][0])
    for v, style in (("re-estimated, margin 0.1", "-"), ("frozen, margin 0.1", "--")):
        r = runs[("planar", v)]
        a = r.after & (r.t < onset + 0.005) if v.startswith("frozen") else r.after
        for i in range(2):
            ax.plot(r.t[a], r.margin_mujoco[a, i], style, color=f"C{i}", label=f"{v}, {'left' if i == 0 else 'right'}")
    ax.axvline(onset, color="0.4", lw=0.8, ls="-.", label=f"frozen: right finger slips (t = {onset:.2f} s)")
    if rf.drop_time is not None:
        ax.axvline(rf.drop_time, color="k", lw=0.8, ls=":", label=f"frozen: dropped (t = {rf.drop_time:.2f} s)")
    ax.axhline(0.0, color="r", ls="--", lw=1, label="cone boundary")
    ax.set_ylim(-0.1, 0.45)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("MuJoCo's cone margin")
    ax.set_title("Issue's trajectory, controller margin 0.1", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    # (c) why: the right finger's force leans out
    ax = axes[2]
    f_mj, f_pr = lean(rf, sc)
    a = rf.after & (rf.t < onset + 0.005)
    ax.plot(rf.t[a], f_mj[a, 1], "C1", label="right finger, MuJoCo")
    ax.plot(rf.t[a], f_pr[a, 1], "C1:", label="right finger, predicted (frozen)")
    ax.plot(rf.t[a], f_mj[a, 0], "C0", label="left finger, MuJoCo")
    ax.plot(rf.t[a], f_pr[a, 0], "C0:", label="left finger, predicted (frozen)")
    ax.axhline(45.0, color="r", ls="--", lw=1, label="cone (μ = 1)")
    ax.axhline(np.degrees(np.arctan(0.9)), color="m", ls="-.", lw=1, label="shrunk cone (margin 0.1)")
    tw = ax.twinx()
    tw.plot(rf.t[a], normal_turn(rf)[a, 0], "C2--", lw=1)
    tw.set_ylabel("left contact: frozen normal off (°)", color="C2")
    ax.set_ylim(36, 46)
    ax.set_xlim(-0.05, 2.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("angle of the force from the true normal (°)")
    ax.set_title("Frozen, margin 0.1: forces against the true cones", fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("A ball in the planar two-finger hand: contact frames frozen at their first position")
    fig.tight_layout()
    fig.savefig(OUT / "grasp_mujoco_ball.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    parts = sys.argv[1:] or ["box", "ball"]
    if "box" in parts:
        main()
    if "ball" in parts:
        ball()
