"""ParaView's own reading of a `splash-tools export-vtk` collection: opens the `.pvd`
with ParaView's PVD reader, as the ParaView application does, and prints as JSON the
number of points at each of its time steps.

Usage: pvpython pv_count.py DIR/STEM.pvd      Needs: Debian's paraview, python3-paraview
"""
import json
import sys

from paraview.simple import PVDReader


def main():
    reader = PVDReader(FileName=sys.argv[1])
    counts = []
    for t in reader.TimestepValues:
        reader.UpdatePipeline(t)
        counts.append(reader.GetDataInformation().GetNumberOfPoints())
    print(json.dumps({"timesteps": len(reader.TimestepValues), "points": counts}))


if __name__ == "__main__":
    main()
