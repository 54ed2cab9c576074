"""Renders the last snapshot of an lbib run (the .pvd written by `lbib run`) to a
PNG without a display: the velocity in the mid x-z plane and the cell meshes in
3D, read with VTK's XML readers and drawn with matplotlib (Agg).

Usage: /usr/bin/python3 tools/render_demo.py SERIES.pvd PNG
       /usr/bin/python3 tools/render_demo.py OUT_DIR PNG   (a folder holding one .pvd)
"""
import glob
import os
import sys
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import vtk  # noqa: E402
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402


def read(cls, path):
    r = cls()
    r.SetFileName(path)
    r.Update()
    return r.GetOutput()


def main(series, png):
    if series.endswith(".pvd"):
        pvd, out_dir = series, os.path.dirname(series) or "."
    else:
        # A folder: only unambiguous with one series in it (the demo names its own).
        out_dir = series
        pvds = sorted(glob.glob(os.path.join(out_dir, "*.pvd")))
        if len(pvds) != 1:
            sys.exit(f"{len(pvds)} .pvd files in {out_dir}: name the series to draw")
        pvd = pvds[0]
    entries = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    last_t = max(float(e.get("timestep")) for e in entries)
    files = [os.path.join(out_dir, e.get("file")) for e in entries if float(e.get("timestep")) == last_t]
    vti = [f for f in files if f.endswith(".vti")][0]
    img = read(vtk.vtkXMLImageDataReader, vti)
    nx, ny, nz = img.GetDimensions()
    u = vtk_to_numpy(img.GetPointData().GetArray("velocity")).reshape(nz, ny, nx, 3)
    fig = plt.figure(figsize=(11, 4.2))
    ax = fig.add_subplot(1, 2, 1)
    sl = u[:, ny // 2, :, 0]
    im = ax.imshow(sl, origin="lower", cmap="RdBu_r", extent=(-0.5, nx - 0.5, -0.5, nz - 0.5))
    fig.colorbar(im, ax=ax, label="u_x (lattice units)")
    ax.set_title(f"u_x in the plane y = {ny // 2}, step {last_t:.0f}")
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    for f in files:
        if not f.endswith(".vtp"):
            continue
        poly = read(vtk.vtkXMLPolyDataReader, f)
        pts = vtk_to_numpy(poly.GetPoints().GetData())
        if poly.GetNumberOfPolys() == 0:
            ax3.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=2)
            continue
        conn = vtk_to_numpy(poly.GetPolys().GetConnectivityArray()).reshape(-1, 3)
        ax3.plot_trisurf(pts[:, 0], pts[:, 1], pts[:, 2], triangles=conn, color="firebrick",
                         edgecolor="none", alpha=0.9, shade=True)
        # the same cell outlined in the slice panel
        ax.plot(pts[:, 0], pts[:, 2], ",", color="k", alpha=0.3)
    ax3.set_xlim(0, nx)
    ax3.set_ylim(0, ny)
    ax3.set_zlim(0, nz)
    ax3.set_box_aspect((nx, ny, nz))
    ax3.set_title("cells (mesh nodes and triangles)")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    print(f"wrote {png} from {os.path.basename(vti)}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
