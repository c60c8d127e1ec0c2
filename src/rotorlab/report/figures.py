"""Figures with matplotlib's Agg canvas (no pyplot, no window, no global state).

:func:`course_figure` draws 004's four panels (its figures 4, 6 and 8): the top view of
the flight with the checkpoints (and the reference paths), x, y, z against time, the
control actions (rotor thrusts), and the attitude angles against time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["course_figure"]


def course_figure(
    path: str | Path,
    *,
    t: ArrayLike,
    position: ArrayLike,
    angles: ArrayLike,
    rotor_thrusts: ArrayLike,
    checkpoints: ArrayLike,
    radii: ArrayLike,
    start: ArrayLike,
    max_rotor_thrust: float,
    paths: dict[str, ArrayLike] | None = None,
    title: str = "",
) -> None:
    """Write the four-panel course figure as a PNG.

    Parameters
    ----------
    path : str or Path
        Output file (PNG).
    t : (K,) array_like
        Time (s).
    position : (K, 3) array_like
        x, y, z (m).
    angles : (K, 3) array_like
        Roll, pitch, yaw (rad); plotted in degrees.
    rotor_thrusts : (K, 4) array_like
        Commanded rotor thrusts (N).
    checkpoints : (C, 3) array_like
        Checkpoints (m); drawn with their radii in the top view.
    radii : (C,) array_like
        Checkpoint radii (m).
    start : (3,) array_like
        Start position (m).
    max_rotor_thrust : float
        Rotor thrust limit (N), drawn as a dashed line (and 0 N, dotted) in the rotor
        panel; the checkpoints' heights are dotted lines in the position panel.
    paths : dict, optional
        Label -> (M, 3) positions of other paths (time-optimal reference, plan) for the
        top view.
    title : str
        Figure title.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    ts = np.asarray(t, dtype=float)
    p = np.asarray(position, dtype=float)
    ang = np.degrees(np.asarray(angles, dtype=float))
    f = np.asarray(rotor_thrusts, dtype=float)
    cps = np.asarray(checkpoints, dtype=float)
    rad = np.broadcast_to(np.asarray(radii, dtype=float), (cps.shape[0],))
    s0 = np.asarray(start, dtype=float)

    fig = Figure(figsize=(12, 9), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 2)
    top = ax[0, 0]
    for label, xyz in (paths or {}).items():
        q = np.asarray(xyz, dtype=float)
        top.plot(q[:, 0], q[:, 1], "--", lw=1.0, label=label)
    top.plot(p[:, 0], p[:, 1], lw=1.5, label="flight")
    top.plot(s0[0], s0[1], "ks", label="start")
    for i, (c, r) in enumerate(zip(cps, rad, strict=True)):
        top.add_patch(Circle((c[0], c[1]), max(r, 0.04), fill=False, color="tab:red"))
        top.annotate(str(i + 1), (c[0], c[1]), textcoords="offset points", xytext=(5, 5))
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("Top view")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best", fontsize="small")
    top.grid(True, alpha=0.3)

    xyz = ax[0, 1]
    lines = [xyz.plot(ts, p[:, j], label=name)[0] for j, name in enumerate("xyz")]
    # the heights the flight must reach: one dotted line per distinct checkpoint height,
    # in the z line's colour, numbered like the top view
    heights: dict[float, list[int]] = {}
    for i, c in enumerate(cps):
        heights.setdefault(round(float(c[2]), 6), []).append(i + 1)
    for k, (zc, ids) in enumerate(sorted(heights.items())):
        xyz.axhline(
            zc,
            color=lines[2].get_color(),
            ls=":",
            lw=0.9,
            label="checkpoint heights (z)" if k == 0 else None,
        )
        xyz.annotate(
            ",".join(map(str, ids)),
            (1.0, zc),
            xycoords=("axes fraction", "data"),
            textcoords="offset points",
            xytext=(-4, 2),
            ha="right",
            fontsize="x-small",
            color=lines[2].get_color(),
        )
    xyz.set_xlabel("t [s]")
    xyz.set_ylabel("position [m]")
    xyz.set_title("Position")
    xyz.legend(loc="best", fontsize="small")
    xyz.grid(True, alpha=0.3)

    u = ax[1, 0]
    styles = ("-", "--", "-.", ":")
    for j in range(f.shape[1]):
        u.plot(ts, f[:, j], lw=1.0, ls=styles[j % len(styles)], label=f"rotor {j + 1}")
    u.axhline(max_rotor_thrust, color="k", ls="--", lw=0.8, label=f"limit {max_rotor_thrust:g} N")
    u.axhline(0.0, color="0.4", ls=":", lw=0.8, label="limit 0 N")
    u.set_xlabel("t [s]")
    u.set_ylabel("rotor thrust command [N]")
    u.set_title("Control actions")
    u.legend(loc="best", fontsize="small")
    u.grid(True, alpha=0.3)

    a = ax[1, 1]
    for j, name in enumerate(("roll φ", "pitch θ", "yaw ψ")):
        a.plot(ts, ang[:, j], label=name)
    a.set_xlabel("t [s]")
    a.set_ylabel("angle [deg]")
    a.set_title("Attitude")
    a.legend(loc="best", fontsize="small")
    a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(str(path), dpi=100)
