"""Three soft fingers on a box: grasp map, force closure with its certificate, Ferrari–Canny ε, the contact forces
that hold the box against gravity; the SCARA grasp's redundancy and manipulability in words."""

from typing import TextIO

__all__ = ["TITLE", "run"]

TITLE = "Contacts and grasps: three soft fingers on a box, force closure, ε, optimal contact forces"


def run(out: TextIO) -> bool:
    import time

    import numpy as np

    import handdyn as hd

    np.set_printoptions(precision=4, suppress=True, linewidth=110)
    ok = True
    grasp = hd.systems.three_soft_finger_grasp()
    cs = grasp.contacts
    print(f"{grasp.name}: box {2 * grasp.half_extents} m, {grasp.mass} kg", file=out)
    for c in cs:
        print(f"  {c}", file=out)
    G = hd.grasp_map(cs)
    print(f"\ngrasp map G (6x{G.shape[1]}), wrench = (f, tau) in the box frame:\n{G}", file=out)

    r = hd.force_closure(cs)
    print(f"\n{r}", file=out)
    f_int = r.internal_force
    assert f_int is not None
    res = float(np.linalg.norm(G @ f_int))
    margins = hd.cone_margins(cs, f_int)
    print(f"  certificate (strictly internal force, normal forces sum to 1): {f_int}", file=out)
    print(f"  |G f| = {res:.2e}, cone margins {margins} (all > 0: strictly inside)", file=out)
    ok &= r.is_force_closure and res < 1e-9 and bool(np.all(margins > 0))
    hull = hd.grasp.force_closure_hull(cs, 8)
    e1 = hd.ferrari_canny(cs, 8, norm="L1")
    einf = hd.ferrari_canny(cs, 8, norm="Linf")
    rho = hd.grasp.characteristic_length(cs)
    print(f"  independent check (Qhull, 8-edge inscribed pyramids): force closure {hull.is_force_closure}", file=out)
    print(f"  Ferrari-Canny epsilon (torques / rho = {rho:.4g} m): L1 {e1:.4f}, Linf {einf:.4f}", file=out)
    ok &= hull.is_force_closure and 0 < e1 <= einf

    F_o = -grasp.gravity_wrench()
    solver = hd.grasp.ContactForceSolver(cs)
    f = solver.solve(F_o)
    print(f"\nholding the box against gravity: G f = {G @ f}", file=out)
    for c, fi, mi in zip(cs, np.split(f, 3), hd.cone_margins(cs, f)):
        print(f"  {c.name:7s} f = {fi}  cone margin {mi:.2e} N", file=out)
    ok &= bool(np.allclose(G @ f, F_o, atol=1e-9)) and bool(np.all(hd.cone_margins(cs, f) >= -1e-9))
    # squeeze harder: track a reference force with 2 N of the certificate's internal force on top
    f2 = solver.solve(F_o, f_ref=2.0 / float(np.max(f_int)) * f_int)
    print(f"  with a 2 N squeeze as reference: smallest margin {hd.cone_margins(cs, f2).min():.3f} N", file=out)
    ok &= bool(hd.cone_margins(cs, f2).min() > 0.1)
    t0 = time.perf_counter()
    for _ in range(200):
        solver.solve(F_o, G, check=False)
    print(f"  re-solve with a new G each tick: {(time.perf_counter() - t0) / 200 * 1e6:.0f} µs", file=out)

    scara = hd.systems.scara_two_finger_grasp()
    props = hd.grasp_properties(scara.G, scara.J_h())
    print(f"\n{scara.name}:", file=out)
    for line in props.describe().splitlines():
        print(f"  {line}", file=out)
    ok &= props.redundant and not props.manipulable

    rng = np.random.default_rng(0)
    frames = hd.systems.random_grasp_frames(rng, 2000, 3)
    hd.grasp.force_closure_quality(frames[:2], "soft", mu=0.5, gamma=0.005)  # compiles the kernels on a first run ever
    t0 = time.perf_counter()
    q = np.asarray(hd.grasp.force_closure_quality(frames, "soft", mu=0.5, gamma=0.005))
    dt = time.perf_counter() - t0
    print(
        f"\nbatched quality of 2000 random 3-soft-finger grasps: {dt * 1e3:.0f} ms, "
        f"{int(np.sum(q > hd.grasp.MARGIN_TOL))} force-closure",
        file=out,
    )
    q0 = hd.force_closure([hd.Contact(g, "soft", mu=0.5, gamma=0.005) for g in frames[0]]).quality
    ok &= abs(float(q[0]) - q0) < 1e-7
    print("\nall grasp checks passed" if ok else "\nGRASP CHECKS FAILED", file=out)
    return bool(ok)


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)
