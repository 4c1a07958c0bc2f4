#!/usr/bin/python3
"""Plots of a molesim run, in the style of the reference paper's figures.

Usage:  /usr/bin/python3 tools/plot.py KIND DIR
        KIND = impact | tips | hammer;  DIR holds results.h5 (and summary.json)

Writes PNG files into DIR and prints the path of each one on stdout, one per
line.  Anything missing from the file (a group, a dataset, a whole figure's
worth of data) is reported on stderr and that figure is skipped; the script
never fails on a partial file.  Exit code: 0 if at least one figure was
written, 1 if none, 2 on bad usage.  The HDF5 layout is described in
docs/hdf5.md.  Needs only numpy, matplotlib (Agg) and h5py.
"""
import os
import re
import sys
import traceback

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402

try:
    import h5py
except ImportError:  # pragma: no cover - reported, not a crash
    h5py = None

DPI = 150
WINDOW_HALF_WIDTH = 0.06  # m, snapshot crop: +-6 cm around the penetrator axis
MAX_SNAPSHOTS = 6

plt.rcParams.update({
    "font.size": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.titlesize": 10,
    "legend.fontsize": 8,
    "legend.framealpha": 0.8,
})


def note(msg):
    print("plot.py: " + msg, file=sys.stderr)


class Skip(Exception):
    """A figure cannot be drawn from this file (missing data): skip it."""


# ----------------------------------------------------------------------------------------------
# reading helpers: every access is tolerant of missing / malformed entries
# ----------------------------------------------------------------------------------------------

def get_attr(obj, name, default=None):
    try:
        v = obj.attrs[name]
    except Exception:
        return default
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.generic):
        return v.item()
    return v


def get_float(obj, name, default=float("nan")):
    v = get_attr(obj, name, None)
    try:
        return float(v)
    except (TypeError, ValueError):
        return default


def get_group(parent, path):
    if parent is None:
        return None
    try:
        g = parent[path]
    except Exception:
        return None
    return g if isinstance(g, h5py.Group) else None


def get_data(parent, path, ndim=None):
    """Dataset as a float array (or None if missing, empty or of the wrong rank)."""
    if parent is None:
        return None
    try:
        d = parent[path]
        if not isinstance(d, h5py.Dataset):
            return None
        a = np.asarray(d[()], dtype=float)
    except Exception:
        return None
    if ndim is not None and a.ndim != ndim:
        return None
    if a.size == 0:
        return None
    return a


def require(**arrays):
    missing = [k for k, v in arrays.items() if v is None]
    if missing:
        raise Skip("missing " + ", ".join(missing))


def same_length(*arrays):
    n = min(len(a) for a in arrays)
    return [a[:n] for a in arrays]


def snapshot_keys(snaps):
    if snaps is None:
        return []
    keys = []
    for k in snaps.keys():
        try:
            keys.append((int(k), k))
        except ValueError:
            pass
    return [k for _, k in sorted(keys)]


def bed_width(f):
    """bed.width from the resolved scenario TOML stored in the root attribute (None if unknown)."""
    text = get_attr(f, "scenario", None)
    if not isinstance(text, str):
        return None
    try:
        import tomllib
        return float(tomllib.loads(text)["bed"]["width"])
    except Exception:
        pass
    m = re.search(r"^\s*\[bed\](.*?)(^\s*\[|\Z)", text, re.S | re.M)
    if m:
        w = re.search(r"^\s*width\s*=\s*([-+0-9.eE]+)", m.group(1), re.M)
        if w:
            try:
                return float(w.group(1))
            except ValueError:
                pass
    return None


class Impact:
    """One impact group (the root for `impact`, /tips/<name>, /wall_contrast/<bottom>)."""

    def __init__(self, g, label=None):
        self.g = g
        self.name = str(get_attr(g, "name", label or os.path.basename(g.name) or "impact"))
        self.label = label or self.name
        self.final_depth = get_float(g, "final_depth_m")
        self.max_depth = get_float(g, "max_depth_m")
        self.stop_time = get_float(g, "stop_time_s")
        self.tip_length = get_float(g, "tip_length_m")
        self.surface_y = get_float(g, "surface_y_m")
        self.bottom = get_attr(g, "bottom", None)
        tr = get_group(g, "trajectory")
        self.t = get_data(tr, "t", 1)
        self.depth = get_data(tr, "depth", 1)
        self.velocity = get_data(tr, "velocity", 1)
        self.force = get_data(tr, "force", 1)
        self.tip_depth = get_data(tr, "tip_depth", 1)
        if self.depth is not None and not np.isfinite(self.final_depth):
            self.final_depth = float(self.depth[-1])
        self.snaps = get_group(g, "snapshots")
        self.snap_keys = snapshot_keys(self.snaps)
        pg = get_group(g, "probes")
        self.probe_depth = get_data(pg, "depth", 1)
        self.probe_vy = get_data(pg, "vy", None)

    @property
    def angle(self):
        m = re.match(r"cone(\d+(?:\.\d+)?)$", self.name)
        return float(m.group(1)) if m else None

    def series(self, what):
        """(t, y) trimmed to a common length, or raise Skip."""
        y = getattr(self, what)
        if self.t is None or y is None:
            raise Skip("%s: trajectory/%s missing" % (self.label, "t" if self.t is None else what))
        return same_length(self.t, y)

    def outline(self, key):
        s = get_group(self.snaps, key)
        ox, oy = get_data(s, "outline_x", 1), get_data(s, "outline_y", 1)
        if ox is None or oy is None:
            return None
        ox, oy = same_length(ox, oy)
        return ox, oy


# ----------------------------------------------------------------------------------------------
# figure output
# ----------------------------------------------------------------------------------------------

class Out:
    def __init__(self, d):
        self.dir = d
        self.written = []

    def save(self, fig, name):
        path = os.path.join(self.dir, name)
        tmp = os.path.join(self.dir, "." + name + ".tmp")
        try:
            fig.savefig(tmp, dpi=DPI, format="png", bbox_inches="tight", pad_inches=0.08)
            os.replace(tmp, path)
        finally:
            plt.close(fig)
            if os.path.exists(tmp):
                os.remove(tmp)
        self.written.append(path)
        print(path, flush=True)


def attempt(out, name, fn, *args):
    """Draw one figure; a Skip or any error is reported and never stops the other figures."""
    try:
        fn(out, *args)
    except Skip as e:
        note("%s skipped: %s" % (name, e))
    except Exception as e:  # a bug or a malformed file: keep going with the other figures
        note("%s failed: %s: %s" % (name, type(e).__name__, e))
        traceback.print_exc(file=sys.stderr)
    finally:
        plt.close("all")


def tip_colors(impacts):
    cmap = plt.get_cmap("viridis")
    n = max(len(impacts), 1)
    cols = {}
    for i, im in enumerate(impacts):
        cols[im.name] = "k" if im.name == "ogive" else cmap(0.9 * i / max(n - 1, 1))
    return cols


def mark_stop(ax, im):
    if np.isfinite(im.stop_time) and im.t is not None and im.stop_time < im.t[-1]:
        ax.axvline(im.stop_time, color="0.5", ls=":", lw=1)


# ----------------------------------------------------------------------------------------------
# impact figures
# ----------------------------------------------------------------------------------------------

def fig_trajectory(out, im, name="trajectory.png", title=None):
    t, depth = im.series("depth")
    panels = [("depth", "depth below surface (mm)", 1e3)]
    if im.velocity is not None:
        panels.append(("velocity", "velocity (m/s, + down)", 1.0))
    if im.force is not None:
        panels.append(("force", "grain force on penetrator (N, + up)", 1.0))
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(6.4, 2.3 * len(panels) + 0.6),
                             squeeze=False)
    axes = axes[:, 0]
    for ax, (what, ylabel, scale) in zip(axes, panels):
        tt, y = im.series(what)
        ax.plot(tt, scale * y, color="C0", lw=1.2)
        ax.set_ylabel(ylabel)
        mark_stop(ax, im)
    ax0 = axes[0]
    if im.tip_depth is not None and im.tip_length > 0:
        tt, y = im.series("tip_depth")
        ax0.plot(tt, 1e3 * y, color="C1", lw=1, ls="--", label="tip point")
        ax0.lines[0].set_label("base" if im.tip_length > 0 else "reference point")
        ax0.legend(loc="upper right")  # the lower right holds the final-depth note
    ax0.invert_yaxis()
    if np.isfinite(im.final_depth):
        ax0.axhline(1e3 * im.final_depth, color="0.5", ls="--", lw=0.8)
        ax0.annotate("final %.1f mm" % (1e3 * im.final_depth), xy=(0.98, 0.08), xycoords="axes fraction",
                     ha="right", va="bottom", fontsize=8, color="0.3")
    axes[-1].set_xlabel("time t (s)")
    axes[-1].set_xlim(t[0], t[-1])
    fig.suptitle(title or "impact of %s" % im.name)
    fig.tight_layout()
    out.save(fig, name)


def pick_snapshots(keys, n=MAX_SNAPSHOTS):
    if len(keys) <= n:
        return list(keys)
    idx = np.unique(np.round(np.linspace(0, len(keys) - 1, n)).astype(int))
    return [keys[i] for i in idx]


def load_snapshot(im, key, width):
    s = get_group(im.snaps, key)
    x, y, r = get_data(s, "x", 1), get_data(s, "y", 1), get_data(s, "r", 1)
    if x is None or y is None or r is None:
        return None
    vx, vy, fo = get_data(s, "vx", 1), get_data(s, "vy", 1), get_data(s, "force", 1)
    n = min(len(x), len(y), len(r))
    snap = {"t": get_float(s, "t"), "x": x[:n], "y": y[:n], "r": r[:n], "key": key}
    snap["speed"] = (np.hypot(vx[:n], vy[:n]) if vx is not None and vy is not None
                     and len(vx) >= n and len(vy) >= n else None)
    snap["force"] = fo[:n] if fo is not None and len(fo) >= n else None
    snap["displacement"] = im.displacement(key, width) if hasattr(im, "displacement") else None
    ol = im.outline(key)
    snap["outline"] = ol
    if ol is not None:
        x0 = 0.5 * (np.min(ol[0]) + np.max(ol[0]))
    else:
        x0 = np.median(x)
    snap["x0"] = x0
    dx = snap["x"] - x0
    if width and width > 0:
        dx = (dx + 0.5 * width) % width - 0.5 * width  # periodic box: bring discs next to the axis
    snap["dx"] = dx
    return snap


def fig_snapshots(out, im, width, name="snapshots.png", color_by="speed", title=None):
    keys = pick_snapshots(im.snap_keys)
    if not keys:
        raise Skip("%s: no snapshots" % im.label)
    snaps = [s for s in (load_snapshot(im, k, width) for k in keys) if s is not None]
    if not snaps:
        raise Skip("%s: snapshots without x/y/r" % im.label)
    plain = all(s[color_by] is None for s in snaps)  # no vx/vy (or force): draw uncolored discs
    if plain and color_by != "speed":
        raise Skip("%s: snapshots have no %s data" % (im.label, color_by))
    if plain:
        note("%s: %s: snapshots have no vx/vy, discs drawn uncolored" % (name, im.label))
    else:
        snaps = [s for s in snaps if s[color_by] is not None]
    # window: +-6 cm (or half the bed) horizontally, from the bed bottom to above the penetrator
    half = WINDOW_HALF_WIDTH
    if width and width > 0:
        half = min(half, 0.5 * width)
    surf = im.surface_y if np.isfinite(im.surface_y) else max(float(np.max(s["y"] + s["r"])) for s in snaps)
    ybot = min(float(np.min(s["y"] - s["r"])) for s in snaps)
    ytop = surf + 0.01
    for s in snaps:
        if s["outline"] is not None:
            ytop = max(ytop, float(np.max(s["outline"][1])) + 0.003)
    ytop = min(ytop, surf + getattr(im, "above", 0.08))  # a long casing: show only its lower part
    # a common color scale over all panels
    vals = np.concatenate([s[color_by] for s in snaps if s[color_by] is not None] or [np.zeros(1)])
    vals = vals[np.isfinite(vals)]
    if plain:
        norm, cmap, clabel = None, None, None
    elif color_by == "displacement":
        vmax = float(np.percentile(vals, 99.5)) if vals.size else 1.0
        norm = Normalize(vmin=0.0, vmax=1e3 * vmax if vmax > 0 else 1.0)
        cmap = plt.get_cmap("viridis")
        clabel = "grain displacement since the previous snapshot (mm)"
    elif color_by == "force":
        pos = vals[vals > 0]
        if pos.size == 0:
            raise Skip("%s: all contact forces are zero" % im.label)
        vmax = float(np.percentile(pos, 99.5))
        vmin = max(float(np.percentile(pos, 5)), vmax * 1e-4)
        norm = LogNorm(vmin=vmin, vmax=max(vmax, vmin * 10))
        cmap = plt.get_cmap("inferno_r")
        clabel = "contact force on the disc |F| (N)"
    else:
        vmax = float(np.percentile(vals, 99.5)) if vals.size else 1.0
        norm = Normalize(vmin=0.0, vmax=vmax if vmax > 0 else 1.0)
        cmap = plt.get_cmap("viridis")
        clabel = "disc speed |v| (m/s)"

    n = len(snaps)
    ncol = min(3, n)
    nrow = int(np.ceil(n / ncol))
    aspect = (ytop - ybot) / (2 * half)
    pw = 3.6
    fig, axes = plt.subplots(nrow, ncol, figsize=(pw * ncol + 1.0, pw * aspect * nrow + 0.9),
                             squeeze=False, sharex=True, sharey=True)
    mappable = None
    for ax, s in zip(axes.flat, snaps):
        sel = (np.abs(s["dx"]) < half + 0.002) & (s["y"] > ybot - 0.002) & (s["y"] < ytop + 0.002)
        dx_mm = 1e3 * s["dx"][sel]
        y_mm = 1e3 * (s["y"][sel] - surf)
        d_mm = 2e3 * s["r"][sel]
        ec = EllipseCollection(d_mm, d_mm, np.zeros_like(d_mm), units="xy",
                               offsets=np.column_stack([dx_mm, y_mm]), offset_transform=ax.transData,
                               cmap=cmap, norm=norm, linewidths=0)
        if plain:
            ec.set_facecolor("0.55")
        else:
            c = s[color_by][sel]
            if color_by == "force":
                c = np.clip(c, norm.vmin, None)
            if color_by == "displacement":
                c = 1e3 * c
            ec.set_array(c)
        ax.add_collection(ec)
        mappable = ec
        if s["outline"] is not None:
            ox = 1e3 * (s["outline"][0] - s["x0"])
            oy = 1e3 * (s["outline"][1] - surf)
            ax.fill(ox, oy, facecolor="0.85", edgecolor="crimson", lw=1.2, zorder=5)
        ax.set_xlim(-1e3 * half, 1e3 * half)
        ax.set_ylim(1e3 * (ybot - surf), 1e3 * (ytop - surf))
        ax.set_aspect("equal")
        ax.grid(False)
        ax.set_facecolor("white")
        if hasattr(im, "panel_title"):
            ax.set_title(im.panel_title(s["key"]))
        else:
            ax.set_title("t = %.1f ms" % (1e3 * s["t"]) if np.isfinite(s["t"]) else "")
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel("x - x$_{axis}$ (mm)")
    for ax in axes[:, 0]:
        ax.set_ylabel("height above free surface (mm)")
    fig.suptitle(title or "bed snapshots, %s" % im.name)
    fig.tight_layout(rect=(0, 0, 0.9, 1))
    if not plain:
        cax = fig.add_axes([0.915, 0.15, 0.018, 0.7])
        cax.grid(False)
        fig.colorbar(mappable, cax=cax, label=clabel, extend="max")
    out.save(fig, name)


class SnapshotSeries:
    """The snapshots of a group that is not an impact (a hammering run): what fig_snapshots needs."""

    def __init__(self, g, name, label):
        self.g = g
        self.name = name
        self.label = label
        self.snaps = get_group(g, "snapshots")
        self.snap_keys = snapshot_keys(self.snaps)
        self.all_keys = list(self.snap_keys)  # snap_keys may be narrowed to the panels drawn
        self.above = 0.02
        # the free surface: the casing tip of the first snapshot sits initial_depth_m below it
        self.surface_y = float("nan")
        d0 = get_float(g, "initial_depth_m")
        ol = self.outline(self.snap_keys[0]) if self.snap_keys else None
        if ol is not None and np.isfinite(d0):
            self.surface_y = float(np.min(ol[1])) + d0

    outline = Impact.outline

    def displacement(self, key, width):
        """|displacement| of each disc of snapshot `key` since the previous stored snapshot, matched
        by disc id (the arrays are re-ordered during a run); None for the first snapshot."""
        i = self.all_keys.index(key)
        if i == 0:
            return None
        cur, prev = get_group(self.snaps, key), get_group(self.snaps, self.all_keys[i - 1])
        ids, pid = get_data(cur, "id", 1), get_data(prev, "id", 1)
        x, y, px, py = (get_data(cur, "x", 1), get_data(cur, "y", 1), get_data(prev, "x", 1), get_data(prev, "y", 1))
        if any(a is None for a in (ids, pid, x, y, px, py)) or len(pid) == 0:
            return None
        ids, pid = ids.astype(np.int64), pid.astype(np.int64)
        where = np.full(int(max(ids.max(), pid.max())) + 1, -1)
        where[pid] = np.arange(len(pid))
        j = where[ids]
        ok = j >= 0
        dx = np.where(ok, x - px[np.maximum(j, 0)], 0.0)
        if width:
            dx = (dx + 0.5 * width) % width - 0.5 * width
        d = np.hypot(dx, np.where(ok, y - py[np.maximum(j, 0)], 0.0))
        d[~ok] = np.nan
        return d

    def panel_title(self, key):
        """Hammer snapshots: 0 after settling, then one every hammer.snapshot_every strokes."""
        every = 1
        text = get_attr(self.g.file, "scenario", "")
        m = re.search(r"^\s*snapshot_every\s*=\s*(\d+)", text if isinstance(text, str) else "", re.M)
        if m:
            every = max(1, int(m.group(1)))
        k = int(key) * every
        return "before the first stroke" if k == 0 else "after stroke %d" % k


def fig_movie(out, im, width, name):
    """An MP4 of the stored snapshots (discs coloured by speed, the outline), when ffmpeg exists.
    Frames are the run's snapshots: `--set run.snapshots=60` gives a smooth movie of an impact."""
    from matplotlib import animation
    if not animation.writers.is_available("ffmpeg"):
        note("%s skipped: ffmpeg not found (apt-get install ffmpeg)" % name)
        return
    keys = im.snap_keys
    if len(keys) < 2:
        raise Skip("%s: fewer than 2 snapshots" % im.label)
    snaps = [s for s in (load_snapshot(im, k, width) for k in keys) if s is not None and s["speed"] is not None]
    if len(snaps) < 2:
        raise Skip("%s: snapshots without x/y/r/vx/vy" % im.label)
    half = WINDOW_HALF_WIDTH if not (width and width > 0) else min(WINDOW_HALF_WIDTH, 0.5 * width)
    surf = im.surface_y if np.isfinite(im.surface_y) else float(np.percentile(snaps[0]["y"] + snaps[0]["r"], 99.5))
    ybot = min(float(np.min(s["y"] - s["r"])) for s in snaps)
    ytop = surf + 0.01
    for s in snaps:
        if s["outline"] is not None:
            ytop = max(ytop, float(np.max(s["outline"][1])) + 0.003)
    ytop = min(ytop, surf + 0.08)
    vals = np.concatenate([s["speed"] for s in snaps])
    vmax = float(np.percentile(vals[np.isfinite(vals)], 99.5)) or 1.0
    norm = Normalize(vmin=0.0, vmax=vmax)
    aspect = (ytop - ybot) / (2 * half)
    dpi = 120
    # H.264 with yuv420p needs even pixel dimensions
    w_in, h_in = 5.6, max(3.0, 4.4 * aspect) + 0.6
    fig, ax = plt.subplots(figsize=(2 * round(w_in * dpi / 2) / dpi, 2 * round(h_in * dpi / 2) / dpi))
    ax.set_xlim(-1e3 * half, 1e3 * half)
    ax.set_ylim(1e3 * (ybot - surf), 1e3 * (ytop - surf))
    ax.set_aspect("equal")
    ax.grid(False)
    ax.set_xlabel("x - x$_{axis}$ (mm)")
    ax.set_ylabel("height above free surface (mm)")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=plt.get_cmap("viridis"))
    fig.colorbar(sm, ax=ax, label="disc speed |v| (m/s)", extend="max", shrink=0.7)
    fig.tight_layout()
    artists = []

    def draw(i):
        for a in artists:
            a.remove()
        artists.clear()
        s = snaps[i]
        sel = (np.abs(s["dx"]) < half + 0.002) & (s["y"] > ybot - 0.002) & (s["y"] < ytop + 0.002)
        d_mm = 2e3 * s["r"][sel]
        ec = EllipseCollection(d_mm, d_mm, np.zeros_like(d_mm), units="xy",
                               offsets=np.column_stack([1e3 * s["dx"][sel], 1e3 * (s["y"][sel] - surf)]),
                               offset_transform=ax.transData, cmap="viridis", norm=norm, linewidths=0)
        ec.set_array(s["speed"][sel])
        artists.append(ax.add_collection(ec))
        if s["outline"] is not None:
            artists.extend(ax.fill(1e3 * (s["outline"][0] - s["x0"]), 1e3 * (s["outline"][1] - surf),
                                   facecolor="0.85", edgecolor="crimson", lw=1.2, zorder=5))
        ax.set_title("%s, t = %.1f ms" % (im.name, 1e3 * s["t"]))
        return artists

    fps = max(2, min(20, len(snaps) // 5))
    anim = animation.FuncAnimation(fig, draw, frames=len(snaps), blit=False)
    path = os.path.join(out.dir, name)
    tmp = os.path.join(out.dir, "." + name + ".tmp.mp4")
    try:
        anim.save(tmp, writer=animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"]), dpi=dpi)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    out.written.append(path)
    print(path, flush=True)


def run_impact(out, f, d):
    im = Impact(f, label="impact")
    width = bed_width(f)
    attempt(out, "trajectory.png", fig_trajectory, im)
    attempt(out, "snapshots.png", fig_snapshots, im, width)
    attempt(out, "snapshots_force.png", fig_snapshots, im, width, "snapshots_force.png", "force")
    attempt(out, "impact.mp4", fig_movie, im, width, "impact.mp4")


# ----------------------------------------------------------------------------------------------
# tips figures (paper Figs. 7, 9-13)
# ----------------------------------------------------------------------------------------------

def load_tips(f):
    tg = get_group(f, "tips")
    if tg is None:
        return []
    tips = []
    for k in tg.keys():
        g = get_group(tg, k)
        if g is not None:
            tips.append(Impact(g, label=k))

    def order(im):  # blunt to sharp, the ogive last
        a = im.angle
        return (0, -a, im.name) if a is not None else (1, 0.0, im.name)
    return sorted(tips, key=order)


def tip_label(im):
    a = im.angle
    return "cone %g°" % a if a is not None else im.name


def fig_tips_lines(out, tips, what, name, ylabel, scale, title, invert=False, only=None):
    sel = tips if only is None else [im for n in only for im in tips if im.name == n]
    cols = tip_colors(tips)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    drawn = 0
    tmax = 0.0
    for im in sel:
        try:
            t, y = im.series(what)
        except Skip as e:
            note("%s: %s" % (name, e))
            continue
        ls = "--" if im.name == "ogive" else "-"
        ax.plot(t, scale * y, color=cols.get(im.name), ls=ls, lw=1.4, label=tip_label(im))
        tmax = max(tmax, float(t[-1]))
        drawn += 1
    if drawn == 0:
        plt.close(fig)
        raise Skip("no tip has trajectory/%s" % what)
    if only is not None and drawn < len(only):
        note("%s: only %d of %s present" % (name, drawn, ", ".join(only)))
    if what == "velocity":
        ax.axhline(0, color="0.5", lw=0.8)
    if invert:
        ax.invert_yaxis()
    ax.set_xlim(0, tmax if tmax > 0 else None)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="best")
    fig.tight_layout()
    out.save(fig, name)


def ogive_base_angle(f):
    text = get_attr(f, "scenario", None) if f is not None else None
    if isinstance(text, str):
        m = re.search(r"^\s*ogive_base_angle_deg\s*=\s*([-+0-9.eE]+)", text, re.M)
        if m:
            try:
                return float(m.group(1))
            except ValueError:
                pass
    return 25.0  # the schema default (the paper's ogive)


def fig_depth_vs_angle(out, tips, f=None):
    cones = [im for im in tips if im.angle is not None and np.isfinite(im.final_depth)]
    ogive = [im for im in tips if im.name == "ogive" and np.isfinite(im.final_depth)]
    if not cones:
        raise Skip("no cone with final_depth_m")
    cones = sorted(cones, key=lambda im: im.angle)
    a = np.array([im.angle for im in cones])
    base = 1e3 * np.array([im.final_depth for im in cones])
    tl = np.array([im.tip_length if np.isfinite(im.tip_length) else np.nan for im in cones])
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot(a, base, "o-", color="C0", label="base of the tip")
    if np.all(np.isfinite(tl)):
        ax.plot(a, base + 1e3 * tl, "s--", color="C0", mfc="none", label="tip point")
    for im in ogive:
        d = 1e3 * im.final_depth
        ax.axhline(d, color="k", ls="--", lw=1)
        xo = ogive_base_angle(f)
        ax.plot([xo], [d], marker="*", color="k", ms=12, ls="--", lw=1,
                label="ogive (base angle %g°), base: %.1f mm" % (xo, d))
    for x, y in zip(a, base):
        ax.annotate("%.1f" % y, (x, y), textcoords="offset points", xytext=(0, -13), ha="center", fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("cone angle α (deg)")
    ax.set_ylabel("final depth below surface (mm)")
    ax.set_title("final depth vs tip angle")
    ax.set_xticks(a)
    ax.legend(loc="best")
    fig.tight_layout()
    out.save(fig, "tips_depth_vs_angle.png")


def fig_outlines(out, tips):
    cols = tip_colors(tips)
    fig, ax = plt.subplots(figsize=(4.6, 5.6))
    drawn = 0
    for im in tips:
        if not im.snap_keys:
            continue
        ol = im.outline(im.snap_keys[0])
        if ol is None:
            continue
        ox, oy = ol
        i = int(np.argmin(oy))
        x_axis = 0.5 * (np.min(ox) + np.max(ox))
        # the point of the tip on the axis: lowest outline point (mid-axis if the bottom is flat)
        x_tip = x_axis if np.isclose(oy[i], np.min(oy)) else ox[i]
        ls = "--" if im.name == "ogive" else "-"
        ax.plot(1e3 * (ox - x_tip), 1e3 * (oy - oy[i]), color=cols.get(im.name), ls=ls, lw=1.5,
                label=tip_label(im))
        drawn += 1
    if drawn == 0:
        plt.close(fig)
        raise Skip("no tip has snapshots/0/outline_x,outline_y")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("height above the tip point (mm)")
    ax.set_title("tip shapes (outlines, tip points aligned)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    out.save(fig, "tips_outlines.png")


def fig_wall_contrast(out, f):
    wg = get_group(f, "wall_contrast")
    if wg is None:
        raise Skip("no /wall_contrast group")
    order = ["standard", "absorbing"]
    names = [k for k in order if k in wg] + sorted(k for k in wg.keys() if k not in order)
    runs = []
    for k in names:
        g = get_group(wg, k)
        if g is None:
            continue
        im = Impact(g, label=k)
        if im.t is None or im.probe_vy is None or im.probe_vy.ndim != 2:
            note("wall_contrast.png: /wall_contrast/%s has no trajectory/t or probes/vy" % k)
            continue
        runs.append((k, im))
    if not runs:
        raise Skip("no /wall_contrast run with probes")
    fig, axes = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 4.2), sharey=True, squeeze=False)
    cmap = plt.get_cmap("plasma")
    for ax, (k, im) in zip(axes[0], runs):
        vy = im.probe_vy
        n = min(len(im.t), vy.shape[0])
        t = im.t[:n]
        npb = vy.shape[1]
        for p in range(npb):
            if im.probe_depth is not None and p < len(im.probe_depth):
                lab = "%g mm below tip" % round(1e3 * im.probe_depth[p], 1)
            else:
                lab = "probe %d" % (p + 1)
            if not np.any(vy[:n, p]):
                lab += " (no discs)"
            ax.plot(t, vy[:n, p], color=cmap(0.85 * p / max(npb - 1, 1)), lw=1.1, label=lab)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_xlim(t[0], t[-1])
        ax.set_xlabel("time t (s)")
        ax.set_title("%s bottom" % k)
    axes[0, 0].set_ylabel("vertical velocity of the medium v$_y$ (m/s, + up)")
    axes[0, -1].legend(loc="best")
    fig.suptitle("velocity below the tip: standard vs absorbing bottom")
    fig.tight_layout()
    out.save(fig, "wall_contrast.png")


def run_tips(out, f, d):
    tips = load_tips(f)
    width = bed_width(f)
    if not tips:
        note("no /tips group (or it is empty): tip figures skipped")
    else:
        attempt(out, "tips_velocity.png", fig_tips_lines, tips, "velocity", "tips_velocity.png",
                "penetrator velocity (m/s, + down)", 1.0, "velocity of the tips")
        attempt(out, "tips_position.png", fig_tips_lines, tips, "depth", "tips_position.png",
                "depth of the tip base below surface (mm)", 1e3, "position of the tip base", True)
        attempt(out, "tips_depth_vs_angle.png", fig_depth_vs_angle, tips, f)
        if any(im.name == "ogive" for im in tips):
            attempt(out, "ogive_vs_cones.png", fig_tips_lines, tips, "depth", "ogive_vs_cones.png",
                    "depth of the tip base below surface (mm)", 1e3, "ogive vs cones", True,
                    ["cone45", "cone25", "ogive"])
        else:
            note("ogive_vs_cones.png skipped: no /tips/ogive")
        attempt(out, "tips_outlines.png", fig_outlines, tips)
        snap_tip = next((im for im in tips if im.name == "cone60" and im.snap_keys), None)
        snap_tip = snap_tip or next((im for im in tips if im.snap_keys), None)
        if snap_tip is not None:
            nm = "snapshots_%s.png" % re.sub(r"[^A-Za-z0-9_.-]", "_", snap_tip.name)
            attempt(out, nm, fig_snapshots, snap_tip, width, nm)
            mv = "impact_%s.mp4" % re.sub(r"[^A-Za-z0-9_.-]", "_", snap_tip.name)
            attempt(out, mv, fig_movie, snap_tip, width, mv)
        else:
            note("tip snapshots skipped: no tip has snapshots")
    if get_group(f, "wall_contrast") is not None:
        attempt(out, "wall_contrast.png", fig_wall_contrast, f)


# ----------------------------------------------------------------------------------------------
# hammer figures
# ----------------------------------------------------------------------------------------------

def fig_staircase(out, f):
    sg = get_group(f, "strokes")
    depth = get_data(sg, "depth_m", 1)
    require(**{"strokes/depth_m": depth})
    idx = get_data(sg, "index", 1)
    if idx is None or len(idx) < len(depth):
        idx = np.arange(1, len(depth) + 1, dtype=float)
    idx, depth = same_length(idx, depth)
    prog = get_data(sg, "progress_m", 1)
    rec = get_data(sg, "recoil_m", 1)
    two = prog is not None or rec is not None
    d0 = get_float(f, "initial_depth_m")
    # the casing's depth through the run: each stroke a step forward with its recoil
    sr = get_group(f, "series")
    st, zc, sk = get_data(sr, "t", 1), get_data(sr, "z_casing", 1), get_data(sr, "stroke", 1)
    cont = st is not None and zc is not None and sk is not None and np.isfinite(d0) and len(st) > 1
    n = 1 + int(cont) + int(two)
    fig, axes = plt.subplots(n, 1, figsize=(6.4, 3.0 * n + 0.4), squeeze=False)
    axes = axes[:, 0]
    if cont:
        st, zc, sk = same_length(st, zc, sk)
        # a stroke's time since its own start, strokes laid end to end (the bed time also holds the
        # settling and pauses, which are not part of the staircase)
        ts = np.zeros_like(st)
        off = 0.0
        for k in np.unique(sk):
            i = np.nonzero(sk == k)[0]
            ts[i] = off + (st[i] - st[i[0]])
            off = ts[i[-1]] + (st[i[-1]] - st[i[-2]] if i.size > 1 else 0.0)
        ax = axes[0]
        ax.plot(1e3 * ts, 1e3 * (d0 + zc), color="C3", lw=1.0)
        ends = [np.nonzero(sk == k)[0][-1] for k in np.unique(sk)]
        ax.plot(1e3 * ts[ends], 1e3 * (d0 + zc[ends]), "o", color="C0", ms=3, label="end of stroke")
        ax.axhline(1e3 * d0, color="0.5", ls=":", lw=0.8)
        ax.invert_yaxis()
        ax.set_xlabel("stroke time, strokes end to end (ms)")
        ax.set_ylabel("casing tip depth (mm)")
        ax.set_title("hammering staircase: casing depth through the strokes")
        ax.legend(loc="upper right")
    ax = axes[int(cont)]
    si, sd = idx, depth
    if np.isfinite(d0):
        si, sd = np.concatenate([[0.0], idx]), np.concatenate([[d0], depth])
    ax.step(si, 1e3 * sd, where="post", color="C0", lw=1.4)
    ax.plot(si, 1e3 * sd, "o", color="C0", ms=3)
    ax.invert_yaxis()
    ax.set_ylabel("depth at stroke end (mm)")
    ax.set_title("penetration per stroke (stroke 0: initial depth)")
    if two:
        axes[-2].sharex(axes[-1])
        ax = axes[-1]
        w = 0.4 if (prog is not None and rec is not None) else 0.7
        if prog is not None:
            i, p = same_length(idx, prog)
            ax.bar(i - (w / 2 if rec is not None else 0), 1e3 * p, width=w, color="C0", label="progress")
        if rec is not None:
            i, r = same_length(idx, rec)
            ax.bar(i + (w / 2 if prog is not None else 0), 1e3 * r, width=w, color="C3", label="recoil")
        ax.axhline(0, color="0.4", lw=0.8)
        ax.set_ylabel("per stroke (mm)")
        ax.legend(loc="best")
    axes[-1].set_xlabel("stroke")
    if len(idx) <= 30:
        axes[-1].set_xticks(np.concatenate([[0.0], idx]) if np.isfinite(d0) else idx)
    fig.tight_layout()
    out.save(fig, "staircase.png")


def first_complete_stroke(stroke):
    s = stroke[np.isfinite(stroke)]
    vals = np.unique(s[s >= 0])
    if vals.size == 0:
        return None
    if vals.size == 1:
        note("stroke_motion.png: only one stroke in the series, plotting it (may be incomplete)")
    return vals[0]  # complete when a later stroke follows it


def fig_stroke_motion(out, f):
    sg = get_group(f, "series")
    if sg is None:
        raise Skip("no /series group")
    t = get_data(sg, "t", 1)
    stroke = get_data(sg, "stroke", 1)
    require(**{"series/t": t, "series/stroke": stroke})
    t, stroke = same_length(t, stroke)
    k = first_complete_stroke(stroke)
    if k is None:
        raise Skip("series/stroke has no stroke index >= 0")
    idx = np.nonzero(stroke == k)[0]
    if idx.size < 2:
        raise Skip("stroke %g has fewer than 2 samples" % k)
    sl = slice(idx[0], idx[-1] + 1)
    tt = t[sl] - t[idx[0]]
    bodies = [("hammer", "C0"), ("casing", "C3"), ("suppressor", "C2")]
    z = {b: get_data(sg, "z_" + b, 1) for b, _ in bodies}
    v = {b: get_data(sg, "v_" + b, 1) for b, _ in bodies}
    a_c = get_data(sg, "a_casing", 1)
    fb = get_data(sg, "force_bed", 1)
    n = len(t)
    ok = lambda a: a is not None and len(a) >= n  # noqa: E731
    panels = []
    if any(ok(a) for a in z.values()):
        panels.append("z")
    if any(ok(a) for a in v.values()):
        panels.append("v")
    if ok(a_c) or ok(fb):
        panels.append("f")
    if not panels:
        raise Skip("series has no z_*/v_*/a_casing/force_bed of the length of t")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(6.8, 2.5 * len(panels) + 0.6), squeeze=False)
    axes = axes[:, 0]
    tscale = 1e3
    ref = z["casing"][idx[0]] if ok(z["casing"]) else 0.0
    for ax, p in zip(axes, panels):
        if p == "z":
            for b, c in bodies:
                if ok(z[b]):
                    ax.plot(tscale * tt, 1e3 * (z[b][sl] - ref), color=c, lw=1.3, label=b)
            ax.set_ylabel("z - z$_{casing}$(start) (mm, + down)")
            ax.legend(loc="best")
        elif p == "v":
            for b, c in bodies:
                if ok(v[b]):
                    ax.plot(tscale * tt, v[b][sl], color=c, lw=1.3, label=b)
            ax.axhline(0, color="0.5", lw=0.8)
            ax.set_ylabel("velocity (m/s, + down)")
            ax.legend(loc="best")
        else:
            if ok(fb):
                ax.plot(tscale * tt, fb[sl], color="C1", lw=1.3, label="bed force on casing")
                ax.set_ylabel("bed force (N)")
                if ok(a_c):
                    ax2 = ax.twinx()
                    ax2.plot(tscale * tt, a_c[sl], color="C3", lw=0.9, alpha=0.6, label="casing acceleration")
                    ax2.set_ylabel("casing acceleration (m/s²)", color="C3")
                    ax2.grid(False)
                    h1, l1 = ax.get_legend_handles_labels()
                    h2, l2 = ax2.get_legend_handles_labels()
                    ax.legend(h1 + h2, l1 + l2, loc="best")
                else:
                    ax.legend(loc="best")
            else:
                ax.plot(tscale * tt, a_c[sl], color="C3", lw=1.2)
                ax.set_ylabel("casing acceleration (m/s²)")
    axes[-1].set_xlabel("time since stroke start (ms)")
    axes[-1].set_xlim(0, tscale * tt[-1])
    fig.suptitle("motion of the three bodies, stroke %g" % k)
    fig.tight_layout()
    out.save(fig, "stroke_motion.png")


LEDGER_TERMS = [("released", "released (spring)", "C0"), ("kinetic", "kinetic", "C1"),
                ("dissipation_internal", "internal dissipation", "C2"), ("work_bed", "work of the bed", "C3"),
                ("work_gravity", "work of gravity", "C4")]


def fig_energy_ledger(out, f):
    lg = get_group(f, "ledger")
    if lg is None:
        raise Skip("no /ledger group")
    terms = [(k, lab, c, get_data(lg, k, 1)) for k, lab, c in LEDGER_TERMS]
    terms = [x for x in terms if x[3] is not None]
    closure = get_data(lg, "closure", 1)
    if closure is None:
        closure = get_data(get_group(f, "strokes"), "energy_closure", 1)
    if not terms and closure is None:
        raise Skip("/ledger has none of %s, closure" % ", ".join(k for k, _, _ in LEDGER_TERMS))
    n = max([len(x[3]) for x in terms] + ([len(closure)] if closure is not None else []))
    idx = get_data(get_group(f, "strokes"), "index", 1)
    if idx is None or len(idx) < n:
        idx = np.arange(1, n + 1, dtype=float)
    idx = idx[:n]
    allv = np.concatenate([x[3] for x in terms]) if terms else np.array([1.0])
    big = np.nanmax(np.abs(allv)) if allv.size else 1.0
    scale, unit = (1e3, "mJ") if big < 1.0 else (1.0, "J")
    panels = (1 if terms else 0) + (1 if closure is not None else 0)
    fig, axes = plt.subplots(panels, 1, sharex=True, figsize=(8.4, 3.2 * panels + 0.4), squeeze=False,
                             gridspec_kw={"height_ratios": [2.2, 1][:panels] if panels == 2 else [1]})
    axes = axes[:, 0]
    if terms:
        ax = axes[0]
        if n <= 40:
            w = 0.8 / len(terms)
            for j, (k, lab, c, a) in enumerate(terms):
                m = min(len(a), n)
                ax.bar(idx[:m] - 0.4 + w * (j + 0.5), scale * a[:m], width=w, color=c, label=lab)
        else:
            for k, lab, c, a in terms:
                m = min(len(a), n)
                ax.plot(idx[:m], scale * a[:m], ".-", color=c, ms=3, lw=1, label=lab)
        ax.axhline(0, color="0.4", lw=0.8)
        ax.set_ylabel("energy per stroke (%s)" % unit)
        ax.set_title("energy ledger per stroke")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if closure is not None:
        ax = axes[-1]
        m = min(len(closure), n)
        ax.bar(idx[:m], scale * closure[:m], width=0.7 if n <= 40 else 0.9, color="0.4")
        ax.axhline(0, color="0.2", lw=0.8)
        ax.set_ylabel("closure error (%s)" % unit)
        if not terms:
            ax.set_title("energy closure per stroke")
    axes[-1].set_xlabel("stroke")
    if n <= 30:
        axes[-1].set_xticks(idx)
    fig.tight_layout()
    out.save(fig, "energy_ledger.png")


def fig_hammer_tips(out, f):
    """hammer.compare_tips: depth vs stroke of every tip, and mean progress per stroke vs cone angle."""
    tg = get_group(f, "tips")
    if tg is None:
        raise Skip("no /tips group")
    rows = []
    for name in tg.keys():
        g = tg[name]
        depth = get_data(g, "strokes/depth_m", 1)
        if depth is None:
            continue
        d0 = get_float(g, "initial_depth_m", depth[0])
        rows.append((name, np.concatenate([[d0], depth]), get_float(g, "mean_progress_per_stroke_m")))
    if not rows:
        raise Skip("no tip has strokes/depth_m")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for k, (name, depth, _) in enumerate(rows):
        a1.plot(np.arange(len(depth)), 1e3 * depth, "-o", ms=3, color="C%d" % (k % 10), label=name)
    a1.invert_yaxis()
    a1.set_xlabel("stroke")
    a1.set_ylabel("tip depth (mm)")
    a1.set_title("hammering: depth vs stroke per tip")
    a1.legend(fontsize=8)
    cones = [(float(n[4:]), m) for n, _, m in rows if n.startswith("cone")]
    cones.sort()
    if cones:
        a2.plot([c[0] for c in cones], [1e3 * c[1] for c in cones], "o-", label="cones")
    for n, _, m in rows:
        if not n.startswith("cone"):
            a2.axhline(1e3 * m, ls="--", color="k", label=n)
    a2.set_xlabel("cone angle (deg)")
    a2.set_ylabel("mean progress per stroke (mm)")
    a2.set_title("multi-cycle tip comparison")
    a2.legend(fontsize=8)
    fig.tight_layout()
    out.save(fig, "hammer_tips.png")


def run_hammer(out, f, d):
    if get_group(f, "tips") is not None:
        attempt(out, "hammer_tips.png", fig_hammer_tips, f)
        return
    attempt(out, "staircase.png", fig_staircase, f)
    attempt(out, "stroke_motion.png", fig_stroke_motion, f)
    attempt(out, "energy_ledger.png", fig_energy_ledger, f)
    if get_group(f, "snapshots") is not None:
        ser = SnapshotSeries(f, str(get_attr(f, "name", "mole")), "hammer")
        width = bed_width(f)
        # at the end of a stroke the bed is at rest (speeds ~0, each disc's net force ~ its weight):
        # what the stroke did is how far it moved the grains
        ser.snap_keys = ser.snap_keys[1:]  # each panel: a stroke's displacements
        attempt(out, "snapshots.png", fig_snapshots, ser, width, "snapshots.png", "displacement",
                "grains moved by the strokes, %s" % ser.name)


# ----------------------------------------------------------------------------------------------

KINDS = {"impact": run_impact, "tips": run_tips, "hammer": run_hammer}


def main(argv):
    if len(argv) != 3 or argv[1] not in KINDS:
        print("usage: %s {%s} DIR" % (os.path.basename(argv[0]), "|".join(KINDS)), file=sys.stderr)
        return 2
    kind, d = argv[1], argv[2]
    if h5py is None:
        note("h5py is not installed: no plots")
        return 1
    path = os.path.join(d, "results.h5")
    if not os.path.isfile(path):
        note("%s not found: no plots" % path)
        return 1
    out = Out(d)
    try:
        with h5py.File(path, "r") as f:
            cmd = get_attr(f, "command", None)
            if cmd is not None and cmd != kind:
                note("results.h5 says command = %r, plotting as %r" % (cmd, kind))
            KINDS[kind](out, f, d)
    except OSError as e:
        note("cannot read %s: %s" % (path, e))
    if not out.written:
        note("no figure written")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
