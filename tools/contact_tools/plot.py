"""contact-plot: the paper's figures from one contact-estimation log.

Writes, as PNG and PDF into --out:

* residual     the momentum residual of every joint with its threshold and
               the detection intervals shaded;
* point_error  contact-point error components (estimate - truth, link
               frame, cm) for pseudoinversion and the particle filter
               (paper Figs. 2, 3, 7, 8); without truth the estimated point;
* force        estimated force components of both methods, the true force
               dashed when the log has it (Figs. 5, 6, 9, 10);
* contact_3d   the contact link's mesh with the true point, both estimates,
               the filter's alternative modes and its particles
               (Figs. 4, 11).

The contact link is the truth's link if the log has truth, else the
filter's most frequent link. Meshes come from the URDF (--urdf, or the
robot.urdf of a contactd --config, default config/lwr4plus/lwr4plus.urdf of
the repository, found from $CONTACT_ROOT or this package's location),
loaded by contact_tools.robot with the estimator's rules (collision meshes,
else visual; fixed links folded in; package:// from the config's
robot.packages).
"""

import argparse
import math
import pathlib
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from contact_tools import contract, evaluate, logdata, robot  # noqa: E402

#: Figure names (each written as NAME.png and NAME.pdf).
FIGURES = ("residual", "point_error", "force", "contact_3d")
DEFAULT_URDF = robot.DEFAULT_URDF
METHOD_TITLES = {"pinv": "pseudoinversion (residual method)", "cpf": "contact particle filter"}
METHOD_COLORS = {
    "truth": "black",
    "pinv": "tab:blue",
    "cpf": "tab:red",
    "alt": "tab:orange",
    "particles": "tab:green",
}
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


ModelError = robot.ModelError
find_urdf = robot.find_urdf


# --------------------------------------------------------------------------
# Helpers.


def intervals(t, mask):
    """(start, end) times of the runs where mask is True."""
    mask = np.asarray(mask, dtype=bool)
    if mask.size == 0:
        return []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.view(np.int8), [0]))))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return [(t[a], t[b - 1] + dt) for a, b in zip(edges[::2], edges[1::2])]


def _caption(fig, text, width=125):
    fig.text(
        0.5,
        0.005,
        "\n".join(textwrap.wrap(text, width)),
        ha="center",
        va="bottom",
        fontsize=8,
        style="italic",
    )


def _note(ax, text):
    # 3-D axes take axes-fraction text only through text2D.
    put = ax.text2D if hasattr(ax, "text2D") else ax.text
    put(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="grey")


def _save(fig, out, name, formats, dpi=150):
    paths = []
    for fmt in formats:
        path = out / f"{name}.{fmt}"
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    plt.close(fig)
    return paths


def _fmt_point(p):
    return "(" + ", ".join(f"{x:.4f}" for x in p) + ") m"


def contact_link(data):
    """(link index, 'truth' or 'cpf' or 'pinv' or None) of the figures."""
    if data.truth is not None:
        link = logdata.most_frequent_link(data.truth.link_index)
        if link:
            return link, "truth"
    for method in ("cpf", "pinv"):
        est = data.estimates(method)
        if est is not None:
            link = logdata.most_frequent_link(est.link_index)
            if link:
                return link, method
    return 0, None


def _true_on(data, est):
    """Truth matched to each estimate sample: (point (k,3), force (k,3),
    link (k,)), NaN / 0 where absent."""
    k = len(est)
    point = np.full((k, 3), np.nan)
    force = np.full((k, 3), np.nan)
    link = np.zeros(k, dtype=np.int64)
    if data.truth is not None:
        idx = evaluate.match_samples(est.utime, data.truth.utime)
        ok = idx >= 0
        point[ok] = data.truth.point_link[idx[ok]]
        force[ok] = data.truth.force_base[idx[ok]]
        link[ok] = data.truth.link_index[idx[ok]]
    return point, force, link


def _time_span(data):
    """(first, last) sample time of the log's time series, s, or None."""
    ends = [
        (s.t[0], s.t[-1])
        for s in (data.joint, data.truth, data.residual, data.pinv, data.cpf)
        if s is not None and len(s)
    ]
    if not ends:
        return None
    lo, hi = min(e[0] for e in ends), max(e[1] for e in ends)
    return (lo, hi) if hi > lo else None


def _shade_detection(ax, data):
    if data.residual is not None:
        for a, b in intervals(data.residual.t, data.residual.in_contact):
            ax.axvspan(a, b, color="gold", alpha=0.18, lw=0)


def _onset_line(ax, data):
    if data.truth is not None:
        i = evaluate.onset_index(data.truth.force_base)
        if i is not None:
            ax.axvline(data.truth.t[i], color="k", ls=":", lw=0.8)


# --------------------------------------------------------------------------
# Figures.


def figure_residual(data):
    """Figure 1: residual per joint with thresholds and detection."""
    res = data.residual
    n = res.residual.shape[1] if res is not None else 7
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(8.5, 1.35 * n + 1.6))
    axes = np.atleast_1d(axes)
    fig.suptitle(f"Momentum residual per joint - {data.name}")
    if res is None:
        _note(axes[0], f"no {contract.CONTACT_RESIDUAL} in this log")
    else:
        for j, ax in enumerate(axes):
            ax.plot(res.t, res.residual[:, j], lw=0.8, color="tab:blue", label="residual $r_i$")
            ax.plot(res.t, res.threshold[:, j], lw=0.8, ls="--", color="grey", label="threshold")
            ax.plot(res.t, -res.threshold[:, j], lw=0.8, ls="--", color="grey")
            _shade_detection(ax, data)
            _onset_line(ax, data)
            ax.set_ylabel(f"$r_{j + 1}$ [N m]")
            ax.grid(alpha=0.3)
        fig.legend(
            *axes[0].get_legend_handles_labels(),
            loc="upper right",
            bbox_to_anchor=(0.97, 1.0),
            fontsize=7,
            ncol=2,
            frameon=False,
        )
    axes[-1].set_xlabel("time [s]")
    if _time_span(data):
        axes[-1].set_xlim(*_time_span(data))
    links = [] if res is None else sorted(set(res.link_index[res.in_contact].tolist()) - {0})
    _caption(
        fig,
        "Momentum residual r (eq. 1) of each joint, N m, with the "
        "detection threshold +/- (dashed). Shaded: samples where "
        f"{contract.CONTACT_RESIDUAL} reports in_contact = 1"
        + (f" (isolated link {', '.join(map(str, links))})" if links else "")
        + "."
        + (" Dotted: true force reaches 5 N." if data.truth is not None else ""),
    )
    # Fixed margins: tight_layout would cost one more full draw.
    height = 1.35 * n + 1.6
    fig.subplots_adjust(
        left=0.11, right=0.97, top=1.0 - 0.6 / height, bottom=1.05 / height, hspace=0.25
    )
    return fig


def figure_point(data, window):
    """Figure 2: point error components (or estimated point) per method."""
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9.5, 7))
    has_truth = data.truth is not None
    link, _ = contact_link(data)
    what = "contact-point error (estimate - truth)" if has_truth else "estimated contact point"
    fig.suptitle(f"{what[0].upper() + what[1:]}, link frame - {data.name}")
    notes = []
    for ax, method in zip(axes, ("pinv", "cpf")):
        est = data.estimates(method)
        ax.set_title(METHOD_TITLES[method], fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_ylabel("error [cm]" if has_truth else "point [cm]")
        if est is None or not np.any(est.has_contact):
            _note(ax, f"no contact estimated on {contract.ROLE_CHANNELS[method]}")
            continue
        if has_truth:
            p_true, _, l_true = _true_on(data, est)
            on = (est.link_index == l_true) & (l_true > 0)
            e = np.where(on[:, None], est.point_link - p_true, np.nan) * 100
            for c in range(3):
                ax.plot(est.t, e[:, c], color=AXIS_COLORS[c], lw=0.9, label=f"$e_{'xyz'[c]}$")
            ax.plot(
                est.t, np.linalg.norm(e, axis=1), color="k", lw=0.6, alpha=0.6, label=r"$\|e\|$"
            )
            wrong = est.has_contact & (l_true > 0) & ~on
            for a, b in intervals(est.t, wrong):
                ax.axvspan(a, b, color="tab:red", alpha=0.12, lw=0)
            m = evaluate.evaluate_method(data.truth, est, data.residual, data.t0_utime, window)
            if m["point_cm"] is not None:
                notes.append(
                    f"{method}: mean |e| {m['point_cm']:.2f} cm over {window[0]:g}-{window[1]:g} s"
                )
        else:
            sel = est.link_index == link
            p = np.where(sel[:, None], est.point_link, np.nan) * 100
            for c in range(3):
                ax.plot(
                    est.t,
                    p[:, c],
                    color=AXIS_COLORS[c],
                    lw=0.9,
                    label=f"$p_{'xyz'[c]}$ (link {link})",
                )
        ax.axvspan(window[0], window[1], color="grey", alpha=0.08, lw=0)
        _onset_line(ax, data)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[-1].set_xlabel("time [s]")
    if _time_span(data):
        axes[-1].set_xlim(*_time_span(data))
    if has_truth:
        p = data.truth.point_link[data.truth.link_index == link]
        caption = (
            f"Components of the position error e = p_hat - p_c, cm, "
            f"in the frame of link {link}, for the true point p_c = "
            f"{_fmt_point(p[0]) if len(p) else '?'}: "
            "pseudoinversion (top, cf. paper Figs. 2, 7) and particle"
            " filter (bottom, Figs. 3, 8). Gaps: no estimate; red: "
            "estimate on another link; grey: evaluation window. " + "; ".join(notes)
        )
    else:
        caption = (
            f"Estimated contact point (link frame of link {link}, "
            "cm) of pseudoinversion (top) and of the particle filter "
            "(bottom). No ground truth in this log; grey: evaluation "
            "window."
        )
    _caption(fig, caption)
    fig.subplots_adjust(left=0.09, right=0.84, top=0.88, bottom=0.18, hspace=0.3)
    return fig


def figure_force(data):
    """Figure 3: estimated force components, true force dashed."""
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9.5, 7))
    fig.suptitle(r"Estimated external force $\hat f_{ext}$, base frame - " + data.name)
    has_truth = data.truth is not None
    for ax, method in zip(axes, ("pinv", "cpf")):
        est = data.estimates(method)
        ax.set_title(METHOD_TITLES[method], fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_ylabel("force [N]")
        if est is not None:
            for c in range(3):
                ax.plot(
                    est.t,
                    est.force_base[:, c],
                    color=AXIS_COLORS[c],
                    lw=0.9,
                    label=rf"$\hat f_{'xyz'[c]}$",
                )
        if has_truth:
            f = np.where(data.truth.has_contact[:, None], data.truth.force_base, 0.0)
            for c in range(3):
                ax.plot(
                    data.truth.t,
                    f[:, c],
                    color=AXIS_COLORS[c],
                    lw=1.0,
                    ls="--",
                    alpha=0.8,
                    label=f"$f_{'xyz'[c]}$ true",
                )
        if est is None or not np.any(est.has_contact):
            _note(ax, f"no contact estimated on {contract.ROLE_CHANNELS[method]}")
        _shade_detection(ax, data)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[-1].set_xlabel("time [s]")
    if _time_span(data):
        axes[-1].set_xlim(*_time_span(data))
    _caption(
        fig,
        "Components of the estimated contact force (base frame, "
        "N) from pseudoinversion (top, cf. paper Figs. 5, 9) and from "
        "the particle filter (bottom, Figs. 6, 10)"
        + ("; dashed: the true applied force" if has_truth else "; no ground truth in this log")
        + ". Shaded: residual detection interval.",
    )
    fig.subplots_adjust(left=0.09, right=0.84, top=0.88, bottom=0.17, hspace=0.3)
    return fig


def _snapshot(data, link, window, at):
    """Index of the filter sample shown in the 3D view (or None)."""
    est = data.cpf
    if est is None:
        return None
    on = est.has_contact & (est.link_index == link)
    if at is not None:
        cand = np.flatnonzero(on & (est.t <= at + 1e-9))
    else:
        cand = np.flatnonzero(on & (est.t >= window[0]) & (est.t <= window[1] + 1e-9))
        if cand.size == 0:
            cand = np.flatnonzero(on)
    return int(cand[-1]) if cand.size else None


def _last_before(est, link, t):
    """Index of the last sample of est on link at or before t."""
    if est is None:
        return None
    cand = np.flatnonzero(est.has_contact & (est.link_index == link) & (est.t <= t + 1e-9))
    return int(cand[-1]) if cand.size else None


def figure_3d(data, urdf, window, at=None, packages=None):
    """Figure 4: the link mesh with true/estimated points and particles."""
    link, source = contact_link(data)
    name = data.link_names.get(link)
    mesh_note = ""
    tri = None
    if link:
        try:
            model = robot.load_robot(urdf, packages)
            if name is None and 0 < link <= model.num_links:
                name = model.link_names[link]
            tri = model.mesh(name if name is not None else link).triangles
        except ModelError as exc:
            mesh_note = f" Mesh not drawn: {exc}."
    fig = plt.figure(figsize=(12, 6.8))
    axes = [fig.add_subplot(1, 2, i + 1, projection="3d") for i in range(2)]
    fig.suptitle(f"Contact on link {link} ({name or '?'}) - {data.name}")

    k = _snapshot(data, link, window, at) if link else None
    t_snap = data.cpf.t[k] if k is not None else (at if at is not None else None)
    marks = []  # (label, point (3,), color, size, marker)
    texts = []
    if data.truth is not None and link:
        sel = np.flatnonzero(data.truth.link_index == link)
        if sel.size:
            marks.append(
                ("true point", data.truth.point_link[sel[-1]], METHOD_COLORS["truth"], 90, "*")
            )
    if t_snap is not None:
        j = _last_before(data.pinv, link, t_snap)
        if j is not None:
            marks.append(
                ("pseudoinversion", data.pinv.point_link[j], METHOD_COLORS["pinv"], 60, "o")
            )
    parts = None
    if k is not None:
        cpf = data.cpf
        marks.append(
            (f"CPF (p={cpf.probability[k]:.2f})", cpf.point_link[k], METHOD_COLORS["cpf"], 60, "o")
        )
        for a in range(1, cpf.num_modes):
            if cpf.mode_link[k, a] != link:
                continue
            prob = cpf.mode_probability[k, a]
            marks.append(
                (
                    f"alternative {a}" if a == 1 else None,
                    cpf.mode_point_link[k, a],
                    METHOD_COLORS["alt"],
                    30 + 170 * prob,
                    "o",
                )
            )
            texts.append((cpf.mode_point_link[k, a], f"p={prob:.2f}"))
    if data.particles is not None and link:
        p = data.particles
        on = np.flatnonzero((p.link_index == link) & (p.num_particles > 0))
        if t_snap is not None and np.any(p.t[on] <= t_snap + 1e-9):
            on = on[p.t[on] <= t_snap + 1e-9]
        if on.size:
            parts = on[-1]

    zoom = 0.04
    focus = marks[0][1] if marks else None
    for i, ax in enumerate(axes):
        # Draw in the order given (mesh, particles, estimates, truth) rather
        # than by matplotlib's depth sort, so no marker hides behind the
        # translucent mesh.
        ax.computed_zorder = False
        box = None
        if i == 1 and focus is not None:
            box = (focus - zoom, focus + zoom)
        if tri is not None:
            shown = tri if box is None else clip_polygons(tri, *box)
            ax.add_collection3d(_mesh_collection(shown))

        def inside(p, box=box):
            """Which points (..., 3) lie in the close-up box (all if none)."""
            p = np.asarray(p)
            if box is None:
                return np.ones(p.shape[:-1], dtype=bool)
            return np.all((p >= box[0]) & (p <= box[1]), axis=-1)

        if parts is not None:
            keep = inside(data.particles.point_link[parts])
            pts = data.particles.point_link[parts][keep]
            w = data.particles.weight[parts][keep]
            ax.scatter(
                pts[:, 0],
                pts[:, 1],
                pts[:, 2],
                s=5,
                c=w,
                cmap="Greens",
                vmin=0,
                vmax=max(w.max(), 1e-12),
                edgecolor="darkgreen",
                linewidths=0.2,
                depthshade=False,
                zorder=2,
                label=(f"particles (t = {data.particles.t[parts]:.3f} s, colour = weight)")
                if i == 0
                else None,
            )
        for z, (label, point, color, size, marker) in enumerate(marks[::-1]):
            if not inside(point):
                continue
            ax.scatter(
                *point,
                s=size,
                color=color,
                marker=marker,
                edgecolor="k",
                linewidths=0.5,
                depthshade=False,
                zorder=3 + z,
                label=label if i == 0 else None,
            )
        for point, text in texts:
            if not inside(point):
                continue
            ax.text(*point, "  " + text, fontsize=7, color="darkorange", zorder=10)
        if box is not None:
            lo, hi = box
        elif tri is not None:
            lo, hi = tri.reshape(-1, 3).min(0), tri.reshape(-1, 3).max(0)
        elif marks:
            pts = np.array([m[1] for m in marks])
            lo, hi = pts.min(0) - zoom, pts.max(0) + zoom
        else:
            lo, hi = -np.ones(3) * 0.1, np.ones(3) * 0.1
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(np.maximum(hi - lo, 1e-6))
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)
        ax.set_zlabel("z [m]", fontsize=8)
        ax.tick_params(labelsize=6)
        if i == 1 and focus is not None and tri is not None:
            d = outward_normal(tri, focus)
            ax.view_init(
                elev=math.degrees(math.asin(np.clip(d[2], -1, 1))),
                azim=math.degrees(math.atan2(d[1], d[0])),
            )
    if not link:
        _note(axes[0], "no contact in this log")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(
            handles[::-1],
            labels[::-1],
            loc="lower center",
            bbox_to_anchor=(0.5, 0.085),
            ncol=len(handles),
            fontsize=8,
            frameon=False,
        )
    where = f"at t = {t_snap:.3f} s" if t_snap is not None else "(no filter estimate on this link)"
    _caption(
        fig,
        f"Left: mesh of link {link} in its own frame (grey); "
        f"right: close-up (+/-{zoom * 100:.0f} cm) seen along the "
        "surface normal (points outside it are left out). Shown: "
        + ("the true contact point (star), " if data.truth is not None else "")
        + f"the pseudoinversion and particle-filter estimates {where}, "
        "the filter's alternative modes (orange, size and label = "
        "probability) and the last particles published before it "
        "(green). Cf. paper Figs. 4, 11. Link chosen from "
        + (
            "the ground truth."
            if source == "truth"
            else f"the most frequent {source or 'estimated'} link."
        )
        + mesh_note,
    )
    fig.subplots_adjust(left=0.02, right=0.97, bottom=0.19, top=0.93, wspace=0.08)
    return fig


def clip_polygons(triangles, lo, hi):
    """Triangles (t, 3, 3) clipped to the box [lo, hi] (Sutherland-Hodgman
    against its six planes): a list of (v, 3) polygons, empty ones dropped."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    t_lo, t_hi = triangles.min(axis=1), triangles.max(axis=1)
    touching = np.all((t_hi >= lo) & (t_lo <= hi), axis=1)
    inside_all = np.all((t_lo >= lo) & (t_hi <= hi), axis=1)
    out = [tri for tri in triangles[touching & inside_all]]
    for poly in triangles[touching & ~inside_all]:
        for axis in range(3):
            for bound, sign in ((lo[axis], 1.0), (hi[axis], -1.0)):
                if len(poly) == 0:
                    break
                d = sign * (poly[:, axis] - bound)  # >= 0 inside
                kept = []
                for i in range(len(poly)):
                    a, b = poly[i], poly[(i + 1) % len(poly)]
                    da, db = d[i], d[(i + 1) % len(poly)]
                    if da >= 0:
                        kept.append(a)
                    if (da >= 0) != (db >= 0):
                        kept.append(a + (b - a) * (da / (da - db)))
                poly = np.array(kept).reshape(-1, 3)
        if len(poly) >= 3:
            out.append(poly)
    return out


def outward_normal(triangles, point):
    """Unit normal of the triangle nearest to point, oriented away from the
    centre of the mesh's bounding box."""
    verts = triangles.reshape(-1, 3)
    centre = 0.5 * (verts.min(axis=0) + verts.max(axis=0))
    near = np.argmin(np.linalg.norm(triangles.mean(axis=1) - point, axis=1))
    a, b, c = triangles[near]
    n = np.cross(b - a, c - a)
    if np.linalg.norm(n) == 0.0:
        n = point - centre
    n = n / (np.linalg.norm(n) or 1.0)
    return n if np.dot(n, point - centre) >= 0 else -n


def _mesh_collection(polygons):
    """Light grey translucent Poly3DCollection."""
    return Poly3DCollection(
        polygons,
        facecolor=(0.78, 0.78, 0.78),
        edgecolor=(0.55, 0.55, 0.55),
        linewidths=0.05,
        alpha=0.22,
        zorder=1,
    )


def make_figures(
    data,
    out,
    urdf,
    window=evaluate.DEFAULT_WINDOW,
    at=None,
    formats=("png", "pdf"),
    say=None,
    dpi=150,
    packages=None,
):
    """Write all figures of a LogData into out; returns the paths
    (packages: the URDF's package map, see contact_tools.robot)."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    builders = {
        "residual": lambda: figure_residual(data),
        "point_error": lambda: figure_point(data, window),
        "force": lambda: figure_force(data),
        "contact_3d": lambda: figure_3d(data, urdf, window, at, packages),
    }
    for name in FIGURES:
        if say:
            say(f"figure {name}")
        paths += _save(builders[name](), out, name, formats, dpi)
    return paths


def parse_args(argv=None):
    parser = argparse.ArgumentParser(
        prog="contact-plot",
        description="Plot one contact-estimation log: residuals and "
        "detection, contact-point errors, forces, and a 3D view"
        " of the contact link (PNG and PDF files).",
    )
    parser.add_argument("log", metavar="LOG", help="LCM log file")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    parser.add_argument(
        "--urdf",
        help="robot URDF for the meshes (default "
        f"<repo>/{DEFAULT_URDF}, repo from $CONTACT_ROOT or "
        "the package location)",
    )
    parser.add_argument(
        "--config",
        metavar="FILE",
        help="contactd config: its robot.urdf (unless --urdf) and robot.packages "
        "(package:// URIs) for the meshes",
    )
    parser.add_argument(
        "--window",
        nargs=2,
        type=float,
        default=list(evaluate.DEFAULT_WINDOW),
        metavar=("START", "END"),
        help="evaluation window, s from the log's first utime (default %(default)s)",
    )
    parser.add_argument(
        "--at",
        type=float,
        metavar="T",
        help="time of the 3D view, s (default: the last filter estimate in the window)",
    )
    parser.add_argument(
        "--format",
        nargs="+",
        default=["png", "pdf"],
        choices=["png", "pdf", "svg"],
        help="file formats (default png pdf)",
    )
    parser.add_argument(
        "--dpi", type=float, default=150.0, help="resolution of the PNG files (default %(default)s)"
    )
    parser.add_argument(
        "--allow-damaged",
        action="store_true",
        help="read a damaged log: skip what is not a whole "
        "event (warned on stderr) instead of failing",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)
    if args.dpi <= 0:
        parser.error("--dpi must be > 0")
    return args


def main(argv=None):
    """Entry point of contact-plot; returns the exit status."""
    args = parse_args(argv)

    def say(text):
        if not args.quiet:
            print(f"contact-plot: {text}", file=sys.stderr, flush=True)

    packages = None
    config_urdf = None
    if args.config:
        try:
            config_urdf, packages = robot.packages_from_config(args.config)
        except ModelError as exc:
            print(f"contact-plot: error: {exc}", file=sys.stderr)
            return 2
    urdf = find_urdf(args.urdf or config_urdf)
    if not urdf.is_file():
        say(f"warning: URDF {urdf} not found; the 3D view has no mesh")
    try:
        data = logdata.read_log(
            args.log, progress=None if args.quiet else say, allow_damaged=args.allow_damaged
        )
    except logdata.LogError as exc:
        print(f"contact-plot: error: {exc}", file=sys.stderr)
        return 2
    for line in logdata.describe_damage(args.log, data.damage):
        print(f"contact-plot: warning: {line}", file=sys.stderr)
    try:
        paths = make_figures(
            data,
            args.out,
            urdf,
            tuple(args.window),
            args.at,
            args.format,
            say,
            args.dpi,
            packages,
        )
    except OSError as exc:
        print(f"contact-plot: error: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
