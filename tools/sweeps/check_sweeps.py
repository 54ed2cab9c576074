#!/usr/bin/python3
"""Asserts that the CSVs of an lbib_sweep run are well formed and physically sane.

    /usr/bin/python3 tools/sweeps/check_sweeps.py CSVDIR [--only name,name]

Run by the `sweeps` ctest on `lbib_sweep --reduced` output, so the sweep tool,
its CSV schema and the physics it measures cannot rot unnoticed. Every tolerance
below says where it comes from. Exit status 0 when all checks pass, 1 otherwise
(each failure is printed).
"""
import csv
import math
import os
import sys

HEADER = ("sweep,observable,stencil,collision,resolution,tau,params,value,reference,error,steps,cells,"
          "wall_s_per_step,cpu_s_per_step,mlups,status,trip_step,detail").split(",")
SWEEPS = {
    "taylor_green": {"ok", "unstable", "unavailable"},
    "poiseuille": {"ok", "unstable", "unavailable"},
    "sphere_drag": {"ok", "unstable", "unavailable"},
    "capsule_shear": {"ok", "unstable", "unavailable"},
    "stability_map": {"stable", "unstable", "unavailable"},
    "membrane_stiffness": {"stable", "unstable", "unavailable"},
    "membrane_interval": {"ok", "unstable", "unavailable"},
}
CSVDIR = "."
EPS = 2.22e-16  # double precision machine epsilon

failures = []


def expect(cond, msg):
    if not cond:
        failures.append(msg)
    return cond


def f(s):
    return float(s) if s not in ("", None) else math.nan


def load(csvdir, name):
    path = os.path.join(csvdir, name + ".csv")
    if not expect(os.path.exists(path), "%s: missing" % path):
        return []
    with open(path, newline="") as fh:
        raw = list(csv.reader(fh))
    if not expect(raw and raw[0] == HEADER, "%s: header %s, expected %s" % (path, raw[0] if raw else None, HEADER)):
        return []
    rows = []
    for i, fields in enumerate(raw[1:], start=2):
        if not expect(len(fields) == len(HEADER), "%s:%d: %d fields, expected %d" % (path, i, len(fields), len(HEADER))):
            continue
        r = dict(zip(HEADER, fields))
        r["line"] = "%s:%d" % (name, i)
        try:
            r["p"] = {k: f(v) for k, v in (kv.split("=", 1) for kv in r["params"].split(";") if kv)}
        except ValueError:
            expect(False, "%s: params not key=number;...: %r" % (r["line"], r["params"]))
            r["p"] = {}
        rows.append(r)
    expect(rows, "%s: no rows" % path)
    return rows


def check_common(name, rows):
    allowed = SWEEPS[name]
    for r in rows:
        where = r["line"]
        expect(r["sweep"] == name, "%s: sweep column %r" % (where, r["sweep"]))
        expect(r["status"] in allowed, "%s: status %r not in %s (%s)" % (where, r["status"], sorted(allowed),
                                                                        r["detail"]))
        if r["status"] == "unavailable":
            # Only the MRT collision may be missing from a build (until it lands).
            expect(r["collision"] == "mrt", "%s: %s/%s unavailable" % (where, r["collision"], r["stencil"]))
            continue
        steps, cells = int(r["steps"]), int(r["cells"])
        expect(cells > 0, "%s: cells %d" % (where, cells))
        if r["status"] in ("ok", "stable"):
            expect(steps > 0, "%s: no steps" % where)
        if steps > 0:
            wall, cpu, mlups = f(r["wall_s_per_step"]), f(r["cpu_s_per_step"]), f(r["mlups"])
            expect(wall > 0 and cpu >= 0 and mlups > 0, "%s: timing %s %s %s" % (where, wall, cpu, mlups))
            # MLUPS is cells / wall time per step of the same run.
            expect(abs(mlups - cells / wall / 1e6) <= 1e-6 * mlups,
                   "%s: MLUPS %g is not cells/wall-per-step %g" % (where, mlups, cells / wall / 1e6))
        if r["status"] == "ok":
            for k in ("value", "reference", "error"):
                expect(math.isfinite(f(r[k])), "%s: %s not finite" % (where, k))
            expect(f(r["error"]) >= 0, "%s: negative error" % where)
        if r["status"] == "unstable" and name in ("stability_map", "membrane_stiffness"):
            ts = int(r["trip_step"]) if r["trip_step"] else -1
            expect(0 <= ts <= r["p"].get("max_steps", math.inf), "%s: trip step %s" % (where, r["trip_step"]))
        if r["status"] == "stable":
            expect(steps == r["p"].get("max_steps"), "%s: stable after %d of %s steps" % (where, steps,
                                                                                         r["p"].get("max_steps")))


def series(rows, key):
    out = {}
    for r in rows:
        if r["status"] == "ok":
            out.setdefault(key(r), []).append(r)
    return {k: sorted(v, key=lambda r: f(r["resolution"])) for k, v in out.items()}


def check_taylor_green(rows):
    s = series(rows, lambda r: (r["collision"], f(r["tau"])))
    expect(any(k[0] == "bgk" for k in s) and any(k[0] == "trt" for k in s), "taylor_green: no BGK or TRT results")
    for (coll, tau), g in s.items():
        for a, b in zip(g, g[1:]):
            ea, eb = f(a["error"]), f(b["error"])
            expect(eb < ea, "taylor_green %s tau %g: error %g at N=%s -> %g at N=%s grows"
                   % (coll, tau, ea, a["resolution"], eb, b["resolution"]))
            # The decay-rate error is O(N⁻²) in diffusive scaling (U0 ∝ 1/N): doubling
            # N divides it by about 4. At coarse N higher orders mix in, so ask for at
            # least first order — at τ = 1 only: near τ = 0.6 (BGK, MRT) and 0.8 (TRT)
            # the leading coefficient nearly cancels and what is left need not scale.
            ratio = f(b["resolution"]) / f(a["resolution"])
            if tau == 1.0:
                expect(eb < ea / ratio, "taylor_green %s tau 1: error %g at N=%s -> %g at N=%s, not even first order"
                       % (coll, ea, a["resolution"], eb, b["resolution"]))


def check_poiseuille(rows):
    s = series(rows, lambda r: (r["collision"], f(r["tau"])))
    expect(any(k[0] == "bgk" for k in s) and any(k[0] == "trt" for k in s), "poiseuille: no BGK or TRT results")
    for (coll, tau), g in s.items():
        lam = (tau - 0.5) ** 2  # BGK's effective Λ; the wall is exact at 3/16 for BGK too
        exact = coll == "trt" or (coll == "bgk" and abs(lam - 3.0 / 16.0) < 1e-6)
        for r in g:
            H, nu, tol = f(r["resolution"]), r["p"]["nu"], r["p"]["conv_tol"]
            # Round-off at the steady state: each step adds O(ε) and the iteration
            # contracts by 1 − νπ²/H² per step, so the fixed point carries about
            # ε H²/(νπ²) (a factor 10 for the constant); plus what is left of the
            # start-up transient, tol times the parabola's first mode (32/π³ ≈ 1.03).
            bound = 1.1 * tol + 10.0 * EPS * H * H / (nu * math.pi ** 2)
            if exact:
                expect(f(r["error"]) <= bound, "poiseuille %s tau %g H %g: error %g above round-off bound %g"
                       % (coll, tau, H, f(r["error"]), bound))
        if not exact and coll == "bgk":
            for r in g:
                # BGK's halfway wall is off by a slip that depends on Λ = (τ − ½)² only:
                # u_s = g (16Λ − 3)/(24ν) (Ginzburg & Adler 1994; zero at Λ = 3/16), so
                # the error over the largest nodal u, g/(2ν)(H²/4 − ¼) for even H, is
                # |16Λ − 3| / (3H² − 3): second order, with a known constant.
                H = f(r["resolution"])
                umax_nodes = H * H / 4.0 - (0.25 if int(H) % 2 == 0 else 0.0)
                pred = abs(16.0 * lam - 3.0) / (12.0 * umax_nodes)
                bound = 1.1 * r["p"]["conv_tol"] + 10.0 * EPS * H * H / (r["p"]["nu"] * math.pi ** 2)
                expect(abs(f(r["error"]) - pred) <= bound + 1e-6 * pred,
                       "poiseuille bgk tau %g H %g: error %.10g, the BGK wall slip predicts %.10g"
                       % (tau, H, f(r["error"]), pred))
        if not exact:
            for a, b in zip(g, g[1:]):
                # Any slip of a halfway wall with fixed rates is a constant times g/ν
                # on top of the exact parabola (the bulk reproduces it exactly): order 2.
                order = math.log(f(a["error"]) / f(b["error"])) / math.log(f(b["resolution"]) / f(a["resolution"]))
                expect(1.8 < order < 2.2, "poiseuille %s tau %g: order %.2f between H=%s and %s"
                       % (coll, tau, order, a["resolution"], b["resolution"]))


def check_sphere(rows):
    s = series(rows, lambda r: r["stencil"])
    expect(set(s) == {"phi2", "phi3", "phi4", "phi4c"}, "sphere_drag: stencils %s" % sorted(s))
    for sten, g in s.items():
        for r in g:
            d = r["p"]["delta"]
            # The IBM sphere is hydrodynamically larger than its marker radius by a
            # layer of less than one cell (each stencil spreads over ≤ 2 cells a side).
            expect(0.0 < d < 1.0, "sphere_drag %s a %s: a_h − a = %g cells" % (sten, r["resolution"], d))
            # Steady state: the tethers carry the momentum input up to the slow creep.
            expect(r["p"]["balance"] < 0.02, "sphere_drag %s a %s: force balance %g" % (sten, r["resolution"],
                                                                                          r["p"]["balance"]))
            expect(r["p"]["Re"] < 0.2, "sphere_drag %s: Re %g is not Stokes flow" % (sten, r["p"]["Re"]))
        for a, b in zip(g, g[1:]):
            # δ stays about constant, so the radius error δ/a falls as the sphere grows.
            expect(f(b["error"]) < f(a["error"]), "sphere_drag %s: error %s at a=%s -> %s at a=%s"
                   % (sten, a["error"], a["resolution"], b["error"], b["resolution"]))


def check_capsule(rows):
    s = series(rows, lambda r: r["stencil"])
    expect(set(s) == {"phi2", "phi3", "phi4", "phi4c"}, "capsule_shear: stencils %s" % sorted(s))
    for sten, g in s.items():
        for r in g:
            ratio = f(r["value"]) / f(r["reference"])
            # D = (25/12) μγ̇a/Gs = (25/4) μγ̇a/Es with Gs = κS/3, Es = 3Gs; a modulus
            # convention mixed up (Gs for Es or κS for Gs) is off by a factor 3.
            expect(0.5 < ratio < 2.0, "capsule_shear %s a %s: D / (25/12 Ca) = %g" % (sten, r["resolution"], ratio))
            th = r["p"]["inclination_deg"]
            # small deformation: the long axis near the extensional axis (45°), tilted
            # towards the flow as Ca grows; positive for u_x = γ̇ z, γ̇ > 0
            expect(25.0 < th < 46.0, "capsule_shear %s a %s: inclination %g°" % (sten, r["resolution"], th))
            expect(r["p"]["settle"] < 0.1, "capsule_shear %s a %s: D still moving by %g" % (sten, r["resolution"],
                                                                                              r["p"]["settle"]))
            expect(abs(r["p"]["volume_drift"]) < 0.01, "capsule_shear %s: volume drift %g" % (sten,
                                                                                              r["p"]["volume_drift"]))
        for a, b in zip(g, g[1:]):
            expect(f(b["error"]) < f(a["error"]), "capsule_shear %s: error %s at a=%s -> %s at a=%s"
                   % (sten, a["error"], a["resolution"], b["error"], b["resolution"]))


def check_hold(rows):
    """Multi-rate membranes: N = 1 is the default step, so its D is the capsule_shear
    phi2 run of the same radius to the last digit printed; the hold adds an error
    that grows with N and stays a perturbation (the forces lag by (N - 1)/2 steps,
    a small part of the capsule's relaxation time mu a / Gs = Ca / shear rate)."""
    caps = {r["resolution"]: r for r in load(CSVDIR, "capsule_shear") if r["stencil"] == "phi2"}
    s = series(rows, lambda r: r["resolution"])
    for a, g in s.items():
        g = sorted(g, key=lambda r: r["p"]["N"])
        expect(g[0]["p"]["N"] == 1, "membrane_interval a %s: no N = 1 row" % a)
        # (Both sweeps run the same radii; a missing or failed partner is a failure.)
        if expect(a in caps and caps[a]["status"] == "ok" and g[0]["status"] == "ok",
                  "membrane_interval a %s: no ok N = 1 row with an ok capsule_shear partner" % a):
            expect(g[0]["value"] == caps[a]["value"], "membrane_interval a %s: N = 1 gives D %s, capsule_shear %s"
                   % (a, g[0]["value"], caps[a]["value"]))
        last = 0.0
        for r in g[1:]:
            if not expect(r["status"] == "ok", "membrane_interval a %s N %g: %s" % (a, r["p"]["N"], r["status"])):
                continue
            h = r["p"]["hold"]
            expect(0.0 <= h < 0.1, "membrane_interval a %s N %g: hold error %g" % (a, r["p"]["N"], h))
            expect(h >= last, "membrane_interval a %s: hold error %g at N %g below %g at a smaller N"
                   % (a, h, r["p"]["N"], last))
            last = h


def check_stability(rows):
    for coll in ("bgk", "trt", "mrt"):
        sub = [r for r in rows if r["collision"] == coll and r["status"] != "unavailable"]
        if not sub:
            expect(coll == "mrt", "stability_map: no %s runs" % coll)
            continue
        tmin, tmax = min(f(r["tau"]) for r in sub), max(f(r["tau"]) for r in sub)
        umin, umax = min(r["p"]["U"] for r in sub), max(r["p"]["U"] for r in sub)
        corner = lambda t, u: [r for r in sub if f(r["tau"]) == t and r["p"]["U"] == u]  # noqa: E731
        # The slow, viscous corner holds for every collision.
        for r in corner(tmax, umin):
            expect(r["status"] == "stable", "stability_map %s: tau %g U %g tripped: %s" % (coll, tmax, umin,
                                                                                          r["detail"]))
        if coll == "bgk":
            # τ → 1/2 at the largest U is Re = U N/ν of order 10⁴ on a layer of a
            # fraction of a cell: BGK must trip, and say so.
            for r in corner(tmin, umax):
                expect(r["status"] == "unstable", "stability_map bgk: tau %g U %g did not trip" % (tmin, umax))


def check_membrane(rows):
    sub = [r for r in rows if r["status"] != "unavailable"]
    if not expect(sub, "membrane_stiffness: no runs"):
        return
    for v in {(r["stencil"], r["p"].get("subdivisions")) for r in sub}:
        vr = [r for r in sub if (r["stencil"], r["p"].get("subdivisions")) == v]
        tmin, tmax = min(f(r["tau"]) for r in vr), max(f(r["tau"]) for r in vr)
        kmin, kmax = min(r["p"]["ks"] for r in vr), max(r["p"]["ks"] for r in vr)
        for r in vr:
            if f(r["tau"]) == tmin and r["p"]["ks"] == kmax:
                expect(r["status"] == "unstable", "membrane_stiffness %s: ks %g tau %g did not trip" % (v, kmax, tmin))
            if f(r["tau"]) == tmax and r["p"]["ks"] == kmin:
                expect(r["status"] == "stable", "membrane_stiffness %s: ks %g tau %g tripped" % (v, kmin, tmax))
            if r["status"] == "stable":
                expect(math.isfinite(f(r["value"])), "%s: D/D0 not finite" % r["line"])
    # test_stability's pair: κS = 1 relaxes, κS = 10 is too stiff (φ2, 642 nodes, τ = 1).
    for r in sub:
        if r["stencil"] == "phi2" and r["p"].get("subdivisions") == 3 and f(r["tau"]) == 1.0:
            if r["p"]["ks"] == 1.0:
                expect(r["status"] == "stable", "membrane_stiffness: ks 1 tau 1 tripped: %s" % r["detail"])
            if r["p"]["ks"] == 10.0:
                expect(r["status"] == "unstable", "membrane_stiffness: ks 10 tau 1 did not trip")
                expect("node speed" in r["detail"] or "stretch" in r["detail"],
                       "membrane_stiffness: ks 10 tripped on %r, not a membrane guard" % r["detail"])


CHECKS = {
    "taylor_green": check_taylor_green,
    "poiseuille": check_poiseuille,
    "sphere_drag": check_sphere,
    "capsule_shear": check_capsule,
    "stability_map": check_stability,
    "membrane_stiffness": check_membrane,
    "membrane_interval": check_hold,
}


def main(argv):
    # CSVDIR [--only name,name]: with --only, the sweeps lbib_sweep ran with the same
    # option (the others' CSVs are not expected).
    if len(argv) not in (2, 4) or (len(argv) == 4 and argv[2] != "--only"):
        raise SystemExit(__doc__)
    csvdir = argv[1]
    only = set(argv[3].split(",")) if len(argv) == 4 else set(CHECKS)
    unknown = only - set(CHECKS)
    if unknown:
        raise SystemExit("check_sweeps: unknown sweep(s) %s; known: %s" % (sorted(unknown), sorted(CHECKS)))
    global CSVDIR
    CSVDIR = csvdir
    counts = {}
    for name, fn in CHECKS.items():
        if name not in only:
            continue
        rows = load(csvdir, name)
        counts[name] = len(rows)
        if rows:
            check_common(name, rows)
            fn(rows)
    for m in failures:
        print("FAIL:", m)
    print("check_sweeps: %s rows in %s; %d failure(s)" % (sum(counts.values()), csvdir, len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
