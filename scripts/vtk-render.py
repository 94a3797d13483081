"""Renders one frame of a `splash-tools export-vtk` collection to a PNG, headless.

    xvfb-run -a pvpython scripts/vtk-render.py DIR/STEM.pvd --time 0.02 --out frame.png

The grains are drawn as spheres (ParaView's Glyph filter scaled by the `radius` array)
coloured by `group` as `splash-tools picture` colours them (-1 incident grain black, 0
bed grain never ejected grey, G1 red, G2 blue, G3 green); the container file beside the
collection (`STEM_container.vtp`), when there is one, as grey lines. The camera looks at the grains from the -y side, a little above. Prints the
number of grains at the rendered time, so a test can count them too.
"""

import argparse
import os

from paraview.simple import (
    ColorBy,
    CreateView,
    GetColorTransferFunction,
    GetScalarBar,
    Glyph,
    PVDReader,
    Render,
    SaveScreenshot,
    Show,
    XMLPolyDataReader,
)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pvd")
    ap.add_argument("--time", type=float, required=True, help="simulated time (s)")
    ap.add_argument("--out", required=True, help="PNG to write")
    args = ap.parse_args()

    reader = PVDReader(FileName=args.pvd)
    times = reader.TimestepValues
    t = min(times, key=lambda x: abs(x - args.time))
    reader.UpdatePipeline(t)
    info = reader.GetDataInformation()
    print(f"time {t} s: {info.GetNumberOfPoints()} grains")

    view = CreateView("RenderView")
    view.ViewSize = [1200, 800]
    if hasattr(view, "UseColorPaletteForBackground"):
        view.UseColorPaletteForBackground = 0
    view.Background = [1.0, 1.0, 1.0]
    view.OrientationAxesVisibility = 1
    view.ViewTime = t

    glyph = Glyph(Input=reader, GlyphType="Sphere")
    glyph.ScaleArray = ["POINTS", "radius"]
    # The sphere source has radius 0.5: twice the radius array gives the grain's size.
    glyph.ScaleFactor = 2.0
    glyph.GlyphMode = "All Points"
    shown = Show(glyph, view)
    ColorBy(shown, ("POINTS", "group"))
    # The colours of `splash-tools picture`: incident black, G1 red, G2 blue, G3 green.
    lut = GetColorTransferFunction("group")
    lut.InterpretValuesAsCategories = 1
    lut.Annotations = ["-1", "incident", "0", "not ejected", "1", "G1", "2", "G2", "3", "G3"]
    lut.IndexedColors = [
        0.0, 0.0, 0.0,
        0.7, 0.7, 0.7,
        0.84, 0.15, 0.16,
        0.12, 0.47, 0.71,
        0.17, 0.63, 0.17,
    ]
    shown.SetScalarBarVisibility(view, True)
    bar = GetScalarBar(lut, view)
    bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]

    box = args.pvd[: -len(".pvd")] + "_container.vtp"
    if os.path.exists(box):
        outline = Show(XMLPolyDataReader(FileName=[box]), view)
        outline.DiffuseColor = outline.AmbientColor = [0.4, 0.4, 0.4]
        outline.LineWidth = 2.0

    # The first render resets the camera to everything shown; then aim at the grains.
    Render(view)
    (x0, x1, y0, y1, z0, z1) = info.GetBounds()
    centre = [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]
    size = max(x1 - x0, y1 - y0, z1 - z0, 0.05)
    view.CameraFocalPoint = centre
    view.CameraPosition = [centre[0], centre[1] - 3.5 * size, centre[2] + 1.2 * size]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    Render(view)
    SaveScreenshot(args.out, view, ImageResolution=[1200, 800])
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
