#!/usr/bin/env python3
"""Independent reading of a `splash-tools export-vtk` collection: the `.pvd` parsed as
XML, every `.vtp` it lists and the container file read with VTK's own
vtkXMLPolyDataReader. Prints one JSON document on stdout; every float is given as the
integer of its IEEE-754 bits, so the caller can compare with the log bit for bit.

Usage: read_vtk.py DIR/STEM.pvd      Needs: pip install vtk
"""
import json
import os
import struct
import sys
import xml.etree.ElementTree as ET

from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def read(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        raise SystemExit(f"{path}: vtkXMLPolyDataReader error {r.GetErrorCode()}")
    return r.GetOutput()


def arrays(poly):
    pd = poly.GetPointData()
    out = {}
    for i in range(pd.GetNumberOfArrays()):
        a = pd.GetArray(i)
        values = vtk_to_numpy(a)
        if a.GetDataTypeAsString() == "double":
            out[a.GetName()] = [bits(v) for v in values.reshape(-1)]
        else:
            out[a.GetName()] = [int(v) for v in values.reshape(-1)]
        out[a.GetName() + ":type"] = a.GetDataTypeAsString()
        out[a.GetName() + ":components"] = a.GetNumberOfComponents()
    return out


def points(poly):
    if poly.GetNumberOfPoints() == 0:
        return []
    return [bits(v) for v in vtk_to_numpy(poly.GetPoints().GetData()).reshape(-1)]


def main():
    pvd = sys.argv[1]
    root = os.path.dirname(pvd)
    frames = []
    for ds in ET.parse(pvd).getroot().iter("DataSet"):
        poly = read(os.path.join(root, ds.get("file")))
        frames.append({
            "time_bits": bits(float(ds.get("timestep"))),
            "points": poly.GetNumberOfPoints(),
            "verts": poly.GetNumberOfVerts(),
            "positions_bits": points(poly),
            "arrays": arrays(poly),
        })
    doc = {"frames": frames}
    box = pvd[: -len(".pvd")] + "_container.vtp"
    if os.path.exists(box):
        poly = read(box)
        lines = poly.GetLines()
        ids = vtk_to_numpy(lines.GetConnectivityArray()) if lines.GetNumberOfCells() else []
        doc["container"] = {
            "positions_bits": points(poly),
            "lines": [int(i) for i in ids],
        }
    json.dump(doc, sys.stdout)


if __name__ == "__main__":
    main()
