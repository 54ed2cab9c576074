#!/usr/bin/python3
"""Charts and the cheapest-configuration table of an lbib_sweep run.

    /usr/bin/python3 tools/sweeps/plot.py CSVDIR IMGDIR [--splice FILE.md]

Reads the CSVs that `lbib_sweep` wrote into CSVDIR and writes into IMGDIR:

  accuracy_<sweep>.png   error against cost (CPU seconds of the run) per
                         observable, the Pareto front marked
  stability_map.png      the (tau, U) plane of the shear layer: stable and
                         tripped runs and the failure boundary per collision
  membrane_stiffness.png the (tau, kappa_S) plane of the capsule at rest, per
                         stencil and mesh, with the failure boundary
  accuracy_membrane_interval.png  the capsule in shear with the model forces held
                         for N steps: cost per step and the error the hold adds,
                         against N

and prints the table of the cheapest configuration per observable and target
error, also written to CSVDIR/cheapest.md. With --splice, the table replaces
the text between `<!-- cheapest:begin -->` and `<!-- cheapest:end -->` in FILE.
Sweeps whose CSV is missing are skipped (a partial run still plots).
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ACCURACY = ["taylor_green", "poiseuille", "sphere_drag", "capsule_shear"]
TITLES = {
    "taylor_green": "Taylor-Green decay rate (vs 2νk²)",
    "poiseuille": "Poiseuille profile, max error / u_max",
    "sphere_drag": "Tethered sphere: hydrodynamic radius |a_h/a − 1|",
    "capsule_shear": "Capsule in shear, Ca = μγ̇a/Gs = 0.03: |D / (25/12 Ca) − 1|",
}
TARGETS = [0.25, 0.1, 0.01, 0.001]
FLOOR = 1e-16  # errors at round-off are drawn here on log axes
DPI = 80


def read(csvdir, name):
    path = os.path.join(csvdir, name + ".csv")
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["p"] = dict(kv.split("=", 1) for kv in r["params"].split(";") if kv) if r["params"] else {}
    return rows


def fnum(s):
    return float(s) if s not in ("", None) else math.nan


def cost(r):
    """CPU seconds of the run (steady against other load on a shared machine)."""
    per = fnum(r.get("cpu_s_per_step", ""))
    if not per > 0:
        per = fnum(r["wall_s_per_step"])
    return per * int(r["steps"])


def pareto(points):
    """Non-dominated (cost, error) points, by increasing cost."""
    front, best = [], math.inf
    for c, e, r in sorted(points, key=lambda t: (t[0], t[1])):
        if e < best:
            front.append((c, e, r))
            best = e
    return front


def label(r):
    parts = []
    if r["collision"] and r["sweep"] in ("taylor_green", "poiseuille"):
        parts.append(r["collision"].upper())
    if r["stencil"] not in ("", "none"):
        parts.append(r["stencil"])
    if r["sweep"] in ("taylor_green", "poiseuille"):
        parts.append("τ=%.4g" % fnum(r["tau"]))
    return " ".join(parts)


def series_key(r):
    if r["sweep"] in ("sphere_drag", "capsule_shear"):
        return r["stencil"]
    return (r["collision"], fnum(r["tau"]))


def plot_accuracy(rows, name, imgdir):
    ok = [r for r in rows if r["status"] == "ok" and fnum(r["error"]) == fnum(r["error"])]
    if not ok:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    groups = {}
    for r in ok:
        groups.setdefault(series_key(r), []).append(r)
    markers = {"bgk": "o", "trt": "s", "mrt": "^"}
    taus = sorted({fnum(r["tau"]) for r in ok})
    cmap = plt.get_cmap("viridis")
    stencil_colours = {"phi2": "C0", "phi3": "C1", "phi4": "C2", "phi4c": "C3"}
    for key in sorted(groups, key=str):
        g = sorted(groups[key], key=lambda r: fnum(r["resolution"]))
        xs = [cost(r) for r in g]
        ys = [max(fnum(r["error"]), FLOOR) for r in g]
        if name in ("sphere_drag", "capsule_shear"):
            kw = dict(color=stencil_colours.get(key, "k"), marker="o")
        else:
            ti = taus.index(key[1]) / max(1, len(taus) - 1)
            kw = dict(color=cmap(0.9 * ti), marker=markers.get(key[0], "x"),
                      linestyle="-" if key[0] == "trt" else "--")
        ax.plot(xs, ys, label=label(g[0]), ms=5, lw=1, **kw)
        for x, y, r in zip(xs, ys, g):
            ax.annotate("%g" % fnum(r["resolution"]), (x, y), fontsize=6, xytext=(2, 2),
                        textcoords="offset points", alpha=0.7)
    front = pareto([(cost(r), max(fnum(r["error"]), FLOOR), r) for r in ok])
    fx = [c for c, _, _ in front]
    fy = [e for _, e, _ in front]
    ax.step(fx, fy, where="post", color="k", lw=2, alpha=0.35, zorder=0, label="Pareto front")
    ax.plot(fx, fy, "o", mfc="none", mec="k", ms=10, mew=1.2, zorder=5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("cost: CPU seconds of the run (numbers: resolution)")
    ax.set_ylabel("relative error")
    ax.set_title(TITLES.get(name, name), fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=6, ncol=2 if len(groups) > 6 else 1, loc="best")
    fig.tight_layout()
    path = os.path.join(imgdir, "accuracy_%s.png" % name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def boundary(points):
    """points: (x, y, unstable) on a grid. For each y, the failure edge in x: the
    geometric mean of the largest x that failed and the next larger x that held.
    Returns [(x_edge, y)] for the y that have both."""
    out = []
    for y in sorted({p[1] for p in points}):
        col = sorted((p[0], p[2]) for p in points if p[1] == y)
        bad = [x for x, u in col if u]
        if not bad:
            continue
        worst = max(bad)
        good = [x for x, u in col if not u and x > worst]
        if good:
            out.append((math.sqrt(worst * min(good)), y))
    return out


def plot_stability(rows, imgdir):
    colls = [c for c in ("bgk", "trt", "mrt") if any(r["collision"] == c and r["status"] != "unavailable"
                                                     for r in rows)]
    if not colls:
        return None
    fig, axes = plt.subplots(1, len(colls) + 1, figsize=(4.0 * (len(colls) + 1), 3.8), squeeze=False)
    axes = axes[0]
    colours = {"bgk": "C3", "trt": "C0", "mrt": "C2"}
    for ax, c in zip(axes, colls):
        sub = [r for r in rows if r["collision"] == c and r["status"] in ("stable", "unstable")]
        st = [r for r in sub if r["status"] == "stable"]
        un = [r for r in sub if r["status"] == "unstable"]
        ax.scatter([fnum(r["tau"]) - 0.5 for r in st], [fnum(r["p"]["U"]) for r in st], marker="o",
                   facecolors="none", edgecolors="C2", label="stable")
        sc = ax.scatter([fnum(r["tau"]) - 0.5 for r in un], [fnum(r["p"]["U"]) for r in un], marker="X",
                        c=[max(1, int(r["trip_step"])) for r in un], cmap="magma", norm=matplotlib.colors.LogNorm(),
                        label="tripped (colour: step)")
        if un:
            fig.colorbar(sc, ax=ax, label="trip step")
        edge = boundary([(fnum(r["tau"]) - 0.5, fnum(r["p"]["U"]), r["status"] == "unstable") for r in sub])
        if edge:
            ax.plot([e[0] for e in edge], [e[1] for e in edge], "-", color=colours[c], lw=2)
        ax.set_xscale("log")
        ax.set_xlabel("τ − 1/2")
        ax.set_ylabel("U (shear-layer speed)")
        n = sub[0]["resolution"] if sub else "?"
        ax.set_title("%s, %s² shear layer, %s steps" % (c.upper(), n, sub[0]["p"].get("max_steps", "?") if sub else "?"),
                     fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
        ax.grid(True, alpha=0.3)
    ax = axes[-1]
    for c in colls:
        sub = [r for r in rows if r["collision"] == c and r["status"] in ("stable", "unstable")]
        edge = boundary([(fnum(r["tau"]) - 0.5, fnum(r["p"]["U"]), r["status"] == "unstable") for r in sub])
        if edge:
            ax.plot([e[0] for e in edge], [e[1] for e in edge], "o-", color=colours[c], label=c.upper())
    ax.set_xscale("log")
    ax.set_xlabel("τ − 1/2")
    ax.set_ylabel("U")
    ax.set_title("failure boundaries (unstable to the left)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = os.path.join(imgdir, "stability_map.png")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_membrane(rows, imgdir):
    sub = [r for r in rows if r["status"] in ("stable", "unstable")]
    if not sub:
        return None
    variants = []
    for r in sub:
        v = (r["stencil"], r["p"].get("subdivisions", "3"))
        if v not in variants:
            variants.append(v)
    fig, axes = plt.subplots(1, len(variants), figsize=(4.4 * len(variants), 3.9), squeeze=False)
    for ax, v in zip(axes[0], variants):
        vr = [r for r in sub if (r["stencil"], r["p"].get("subdivisions", "3")) == v]
        st = [r for r in vr if r["status"] == "stable"]
        un = [r for r in vr if r["status"] == "unstable"]
        ax.scatter([fnum(r["tau"]) - 0.5 for r in st], [fnum(r["p"]["ks"]) for r in st], marker="o",
                   facecolors="none", edgecolors="C2", label="stable")
        sc = ax.scatter([fnum(r["tau"]) - 0.5 for r in un], [fnum(r["p"]["ks"]) for r in un], marker="X",
                        c=[max(1, int(r["trip_step"])) for r in un], cmap="magma", norm=matplotlib.colors.LogNorm(),
                        label="tripped (colour: step)")
        if un:
            fig.colorbar(sc, ax=ax, label="trip step")
        # failure edge in κS for each τ: between the stiffest stable and the next
        # stiffer tripped run
        edge = []
        for t in sorted({fnum(r["tau"]) for r in vr}):
            col = sorted((fnum(r["p"]["ks"]), r["status"] == "unstable") for r in vr if fnum(r["tau"]) == t)
            good = [k for k, u in col if not u]
            bad = [k for k, u in col if u and (not good or k > max(good))]
            if good and bad:
                edge.append((t - 0.5, math.sqrt(max(good) * min(bad))))
        if edge:
            ax.plot([e[0] for e in edge], [e[1] for e in edge], "k-", lw=2, label="failure boundary")
            # guides through the boundary point nearest τ = 1: constant κS/ν (viscous
            # number κS Δt/(μ Δx)) and constant lattice κS (inertial κS Δt²/(ρ Δx³))
            x0, y0 = min(edge, key=lambda e: abs(e[0] - 0.5))
            xs = [min(e[0] for e in edge), max(e[0] for e in edge)]
            ax.plot(xs, [y0 * x / x0 for x in xs], ":", color="C0", label="κS/ν = const (viscous)")
            ax.plot(xs, [y0, y0], "--", color="C1", label="κS = const (inertial)")
        # one scene (fixed Δx, ν, κS) at smaller and smaller Δt: κS ∝ (τ − ½)²
        kmax = max(fnum(r["p"]["ks"]) for r in vr)
        tmax = max(fnum(r["tau"]) for r in vr) - 0.5
        xs = [tmax * 10 ** (-0.25 * i) for i in range(9)]
        ax.plot(xs, [kmax * (x / tmax) ** 2 for x in xs], "-.", color="0.4", lw=1, label="Δt ↓ for one scene")
        kmin = min(fnum(r["p"]["ks"]) for r in vr)
        ax.set_ylim(0.5 * kmin, 2.0 * kmax)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("τ − 1/2  (∝ Δt at fixed Δx, ν)")
        ax.set_ylabel("κS (lattice; ∝ Δt² at fixed Δx, κS)")
        nodes = vr[0]["p"].get("nodes", "?")
        ax.set_title("Skalak capsule at rest, %s, %s nodes, %s steps" % (v[0], nodes, vr[0]["p"].get("max_steps", "?")),
                     fontsize=8)
        ax.legend(fontsize=6, loc="lower right")
        ax.grid(True, which="major", alpha=0.3)
    fig.tight_layout()
    path = os.path.join(imgdir, "membrane_stiffness.png")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_hold(rows, imgdir):
    """Multi-rate membranes, per capsule radius: the CPU time per step against the
    interval N (left) and the error the hold adds, |D(N)/D(1) - 1|, against N
    (right); the error against theory is that of capsule_shear at N = 1."""
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        return None
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.6, 4.0))
    radii = sorted({fnum(r["resolution"]) for r in ok})
    for i, a in enumerate(radii):
        g = sorted([r for r in ok if fnum(r["resolution"]) == a], key=lambda r: fnum(r["p"]["N"]))
        colour = "C%d" % i
        ns = [fnum(r["p"]["N"]) for r in g]
        per = [1e3 * cost(r) / int(r["steps"]) for r in g]
        ax.plot(ns, per, "o-", color=colour, ms=5, lw=1,
                label="a = %g (error vs theory %.3g)" % (a, fnum(g[0]["error"])))
        h = [(n, fnum(r["p"]["hold"])) for n, r in zip(ns, g) if n > 1]
        if h:
            bx.plot([n for n, _ in h], [max(v, FLOOR) for _, v in h], "o-", color=colour, ms=5, lw=1,
                    label="a = %g" % a)
    for axes, ylabel, title, fs in ((ax, "CPU ms per step", "Capsule in shear (phi2): cost per step", 6),
                                    (bx, "|D(N) / D(1) - 1|", "Error the hold adds to the Taylor deformation", 7)):
        axes.set_xscale("log", base=2)
        axes.set_yscale("log")
        axes.set_xlabel("N (steps between model force evaluations)")
        axes.set_ylabel(ylabel)
        axes.set_title(title, fontsize=9)
        axes.grid(True, alpha=0.3)
        if axes.lines:
            axes.legend(fontsize=fs)
    fig.tight_layout()
    path = os.path.join(imgdir, "accuracy_membrane_interval.png")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def config_text(r):
    bits = []
    if r["sweep"] in ("taylor_green", "poiseuille"):
        bits.append(r["collision"].upper())
        bits.append("τ = %.4g" % fnum(r["tau"]))
    else:
        bits.append(r["stencil"])
        bits.append(r["collision"].upper())
    unit = {"taylor_green": "N", "poiseuille": "H", "sphere_drag": "a", "capsule_shear": "a"}[r["sweep"]]
    bits.append("%s = %g" % (unit, fnum(r["resolution"])))
    return ", ".join(bits)


def cheapest_table(data):
    lines = ["| observable | target error | cheapest configuration | error | cost (CPU s) | steps × cells |",
             "|---|---|---|---|---|---|"]
    for name in ACCURACY:
        rows = data.get(name)
        if not rows:
            continue
        ok = [r for r in rows if r["status"] == "ok" and fnum(r["error"]) == fnum(r["error"])]
        for t in TARGETS:
            hit = [r for r in ok if fnum(r["error"]) <= t]
            if not hit:
                best = min(ok, key=lambda r: fnum(r["error"])) if ok else None
                lines.append("| %s | ≤ %g %% | not reached (best: %s, %.3g %%) | | | |" % (
                    name, 100 * t, config_text(best) if best else "-", 100 * fnum(best["error"]) if best else math.nan))
                break  # tighter targets are not reached either
            r = min(hit, key=cost)
            lines.append("| %s | ≤ %g %% | %s | %.2g %% | %.3g | %.3g |" % (
                name, 100 * t, config_text(r), 100 * fnum(r["error"]), cost(r), int(r["steps"]) * int(r["cells"])))
    return "\n".join(lines) + "\n"


def splice(path, table):
    with open(path) as f:
        text = f.read()
    begin, end = "<!-- cheapest:begin -->", "<!-- cheapest:end -->"
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise SystemExit("%s has no %s ... %s markers" % (path, begin, end))
    text = text[:i + len(begin)] + "\n" + table + text[j:]
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv):
    args = argv[1:]
    splice_into = None
    if "--splice" in args:
        k = args.index("--splice")
        if k + 1 >= len(args):
            raise SystemExit(__doc__)
        splice_into = args[k + 1]
        del args[k:k + 2]
    if len(args) != 2:
        raise SystemExit(__doc__)
    csvdir, imgdir = args
    os.makedirs(imgdir, exist_ok=True)
    data = {n: read(csvdir, n) for n in ACCURACY + ["stability_map", "membrane_stiffness", "membrane_interval"]}
    if not any(data.values()):
        raise SystemExit("no sweep CSVs in %s" % csvdir)
    written = []
    for n in ACCURACY:
        if data[n]:
            written.append(plot_accuracy(data[n], n, imgdir))
    if data["stability_map"]:
        written.append(plot_stability(data["stability_map"], imgdir))
    if data["membrane_stiffness"]:
        written.append(plot_membrane(data["membrane_stiffness"], imgdir))
    if data["membrane_interval"]:
        written.append(plot_hold(data["membrane_interval"], imgdir))
    for p in written:
        if p:
            print("wrote", p)
    table = cheapest_table(data)
    with open(os.path.join(csvdir, "cheapest.md"), "w") as f:
        f.write(table)
    print()
    print(table)
    if splice_into:
        splice(splice_into, table)
        print("spliced the table into", splice_into)


if __name__ == "__main__":
    main(sys.argv)
