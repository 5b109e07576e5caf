"""Runs and plots of docs/tutorial_control_mujoco.md (grasp control on MuJoCo).

    PYTHONPATH=src python docs/plots_grasp_mujoco.py

writes docs/img/grasp_mujoco_*.png and prints the table of the tutorial. The runs are those of
tests/test_grasp_mujoco.py (same scenes, gains, trajectory and variants).
"""

from __future__ import annotations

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


def scene(name: str, **options: object) -> hd.GraspScene:
    return hd.planar_box_scene(**options) if name == "planar" else hd.trifinger_box_scene(**options)  # type: ignore


def trajectory(name: str, sc: hd.GraspScene) -> object:
    if name == "planar":
        return hd.object_trajectory(sc.g_po0, T, [0.02, 0.02], np.radians(15))
    return hd.object_trajectory(sc.g_po0, T, [0.0, 0.02, 0.02], np.radians(15), np.ones(3) / np.sqrt(3))


def run(name: str, variant: str) -> hd.GraspRun:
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


if __name__ == "__main__":
    main()
