#!/usr/bin/python3
"""peer_vtk.py: render one scene of `make accuracy` with VTK's CPU ray
caster (vtkFixedPointVolumeRayCastMapper), as a peer on the accuracy plot.

    peer_vtk.py SCENE VOLUME.nrrd OUT.png SAMPLE_DISTANCE REPEAT

SCENE is a scene file in pvr's language (the subset make accuracy uses:
image, opacity scalar/gradient, color, shading phong, light, rotate);
VOLUME the same volume as NRRD.  Prints "ms M" (median over REPEAT
renders after one untimed render) and writes the last frame as an RGB
PNG over black.  Needs a display: run it under xvfb-run.

The view is pvr's: the volume centred, its largest dimension spanning the
image width at zoom 1, parallel projection, the view matrix the product
of the `rotate` lines (each turns the object, right-handed, eye +z toward
the viewer); the light is a camera light toward (lx, ly, lz) in eye
space; opacity is per voxel length (scalar opacity unit distance 1).
VTK has no depth cueing and no min-opacity or max-ray-opacity knob, so
scenes with depth cueing are not comparable and the caller skips them.
"""
import math
import statistics
import sys
import time

import vtk


def rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "x":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)]
            for i in range(3)]


def parse(path):
    sc = {"image": (256, 256), "scalar": [], "gradient": [], "color": [],
          "phong": None, "light": (0.0, 0.0, 1.0), "view": None,
          "depthcue": False}
    v = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    with open(path) as f:
        for line in f:
            w = line.split("#", 1)[0].split()
            if not w:
                continue
            if w[0] == "image":
                sc["image"] = (int(w[1]), int(w[2]))
            elif w[0] == "opacity" and w[1] in ("scalar", "gradient"):
                sc[w[1]] = [float(x) for x in w[2:]] if w[2] != "off" else []
            elif w[0] == "color":
                sc["color"] = [float(x) for x in w[1:]]
            elif w[0] == "shading" and w[1] == "phong":
                sc["phong"] = [float(x) for x in w[2:6]]
            elif w[0] == "light":
                sc["light"] = tuple(float(x) for x in w[1:4])
            elif w[0] == "depthcue":
                sc["depthcue"] = True
            elif w[0] == "rotate":
                v = mul(rot(w[1], float(w[2])), v)
            elif w[0] == "view" and w[1] == "reset":
                v = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    sc["view"] = v
    return sc


def raw_reader(path):
    """A vtkImageReader2 for an attached raw NRRD as vp_nrrd_write writes
    it (Debian's vtkNrrdReader is the MPI one and fails without MPI)."""
    with open(path, "rb") as f:
        data = f.read(65536)
    end = data.find(b"\n\n")
    if not data.startswith(b"NRRD") or end < 0:
        raise SystemExit("peer_vtk: error: '%s': not an attached NRRD" % path)
    fields = {}
    for line in data[:end].decode("ascii", "replace").splitlines()[1:]:
        if ":" in line and not line.startswith("#"):
            k, v = line.split(":", 1)
            fields[k.strip()] = v.strip()
    if fields.get("encoding", "raw") != "raw":
        raise SystemExit("peer_vtk: error: '%s': encoding '%s' (expected raw)"
                         % (path, fields.get("encoding")))
    sizes = [int(x) for x in fields["sizes"].split()]
    r = vtk.vtkImageReader2()
    r.SetFileName(path)
    r.SetFileDimensionality(3)
    r.SetDataExtent(0, sizes[0] - 1, 0, sizes[1] - 1, 0, sizes[2] - 1)
    r.SetHeaderSize(end + 2)
    t = fields["type"]
    if t in ("uint8", "uchar", "unsigned char"):
        r.SetDataScalarTypeToUnsignedChar()
    elif t in ("uint16", "ushort", "unsigned short"):
        r.SetDataScalarTypeToUnsignedShort()
    else:
        r.SetDataScalarTypeToFloat()
    if fields.get("endian", "little") == "little":
        r.SetDataByteOrderToLittleEndian()
    else:
        r.SetDataByteOrderToBigEndian()
    r.SetDataSpacing(1, 1, 1)
    r.SetDataOrigin(0, 0, 0)
    return r


def main(argv):
    if len(argv) != 6:
        sys.stderr.write("usage: peer_vtk.py SCENE VOLUME.nrrd OUT.png "
                         "SAMPLE_DISTANCE REPEAT\n")
        return 2
    sc = parse(argv[1])
    w, h = sc["image"]
    reader = raw_reader(argv[2])
    reader.Update()
    img = reader.GetOutput()
    img.SetOrigin(0, 0, 0)
    img.SetSpacing(1, 1, 1)
    dims = img.GetDimensions()

    prop = vtk.vtkVolumeProperty()
    op = vtk.vtkPiecewiseFunction()
    s = sc["scalar"]
    for i in range(0, len(s), 2):
        op.AddPoint(s[i], s[i + 1])
    prop.SetScalarOpacity(op)
    prop.SetScalarOpacityUnitDistance(1.0)
    g = sc["gradient"]
    if g:
        go = vtk.vtkPiecewiseFunction()
        for i in range(0, len(g), 2):
            go.AddPoint(g[i], g[i + 1])
        prop.SetGradientOpacity(go)
    col = vtk.vtkColorTransferFunction()
    c = sc["color"]
    if c:
        for i in range(0, len(c), 4):
            col.AddRGBPoint(c[i], c[i + 1], c[i + 2], c[i + 3])
    else:
        col.AddRGBPoint(0, 1, 1, 1)
        col.AddRGBPoint(65535, 1, 1, 1)
    prop.SetColor(col)
    prop.SetInterpolationTypeToLinear()
    if sc["phong"]:
        a, d, sp, n = sc["phong"]
        prop.ShadeOn()
        prop.SetAmbient(a)
        prop.SetDiffuse(d)
        prop.SetSpecular(sp)
        prop.SetSpecularPower(n)
    else:
        prop.ShadeOff()

    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputConnection(reader.GetOutputPort())
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(float(argv[4]))
    mapper.SetImageSampleDistance(1.0)
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    ren = vtk.vtkRenderer()
    ren.SetBackground(0, 0, 0)
    ren.AddVolume(volume)
    ren.RemoveAllLights()
    light = vtk.vtkLight()
    light.SetLightTypeToCameraLight()
    light.SetPosition(*sc["light"])
    light.SetFocalPoint(0, 0, 0)
    light.SetIntensity(1.0)
    ren.AddLight(light)
    ren.SetAutomaticLightCreation(0)

    v = sc["view"]
    centre = [(d - 1) / 2.0 for d in dims]
    maxd = float(max(dims))
    cam = ren.GetActiveCamera()
    cam.ParallelProjectionOn()
    cam.SetFocalPoint(*centre)
    # eye z and y axes in object space are the rows 2 and 1 of the view
    cam.SetPosition(*[centre[i] + 4 * maxd * v[2][i] for i in range(3)])
    cam.SetViewUp(*v[1])
    cam.SetParallelScale(maxd * h / (2.0 * min(w, h)))
    cam.SetClippingRange(0.1, 16 * maxd)

    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(w, h)
    win.AddRenderer(ren)
    win.Render()
    times = []
    for _ in range(max(1, int(argv[5]))):
        t0 = time.perf_counter()
        win.Render()
        times.append((time.perf_counter() - t0) * 1000.0)
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.Update()
    out = vtk.vtkPNGWriter()
    out.SetFileName(argv[3])
    out.SetInputConnection(grab.GetOutputPort())
    out.Write()
    print("ms %.3f" % statistics.median(times))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
