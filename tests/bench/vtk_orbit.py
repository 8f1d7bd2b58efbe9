#!/usr/bin/python3
# vtk_orbit.py: the benchmark orbit through VTK's CPU ray caster
# (vtkFixedPointVolumeRayCastMapper), for scripts/bench_orbit.sh.  Same
# volume and look as the bench scene (VolPack's rendervolume settings:
# scalar opacity 0 at 0 to 1 at 24, gradient opacity 0 below 5 to 1 at
# 20, Phong 0.18/0.35/0.39/10, one sample per voxel), an offscreen
# window (run it under xvfb-run), FRAMES views around the vertical axis
# after one untimed frame.  Prints one line:
#   vtk MS_MEDIAN MS_MAX PEAK_RSS_BYTES VOXELS
#
#   vtk_orbit.py VOLUME.nrrd|VOLUME.den SIZE FRAMES THREADS
import resource
import sys
import time

import vtk


def volume_layout(path):
    """Header size and dims (x fastest) of a uint8 raw NRRD or a .den."""
    with open(path, 'rb') as f:
        data = f.read(65536)
    if path.endswith('.den'):
        # VolPack's .den: 62-byte header, dims as 3 little-endian shorts at 50
        import struct
        return 62, struct.unpack('<3h', data[50:56])
    end = data.index(b'\n\n')
    dims = None
    for line in data[:end].decode().splitlines():
        if line.startswith('sizes:'):
            dims = tuple(int(v) for v in line.split()[1:])
        if line.startswith('encoding:') and 'raw' not in line:
            sys.exit('vtk_orbit: %s: only raw NRRD is read' % path)
        if line.startswith('type:') and 'uint8' not in line:
            sys.exit('vtk_orbit: %s: only uint8 is read' % path)
    return end + 2, dims


def main():
    path, size, frames, threads = (sys.argv[1], int(sys.argv[2]),
                                   int(sys.argv[3]), int(sys.argv[4]))
    skip, dims = volume_layout(path)
    n = dims[0] * dims[1] * dims[2]
    reader = vtk.vtkImageReader()
    reader.SetFileName(path)
    reader.SetHeaderSize(skip)
    reader.SetDataScalarTypeToUnsignedChar()
    reader.SetFileDimensionality(3)
    reader.SetDataExtent(0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1)
    reader.Update()
    img = reader.GetOutput()

    op = vtk.vtkPiecewiseFunction()
    op.AddPoint(0, 0)
    op.AddPoint(24, 1)
    op.AddPoint(255, 1)
    gop = vtk.vtkPiecewiseFunction()
    gop.AddPoint(0, 0)
    gop.AddPoint(5, 0)
    gop.AddPoint(20, 1)
    gop.AddPoint(221, 1)
    col = vtk.vtkColorTransferFunction()
    col.AddRGBPoint(0, 1, 1, 1)
    col.AddRGBPoint(255, 1, 1, 1)
    prop = vtk.vtkVolumeProperty()
    prop.SetScalarOpacity(op)
    prop.SetGradientOpacity(gop)
    prop.SetColor(col)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOn()
    prop.SetAmbient(0.18)
    prop.SetDiffuse(0.35)
    prop.SetSpecular(0.39)
    prop.SetSpecularPower(10)

    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputData(img)
    mapper.SetNumberOfThreads(threads)
    mapper.SetSampleDistance(1.0)
    mapper.SetAutoAdjustSampleDistances(0)
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    ren = vtk.vtkRenderer()
    ren.AddVolume(volume)
    ren.SetBackground(0, 0, 0)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.AddRenderer(ren)
    win.SetSize(size, size)
    ren.ResetCamera()
    cam = ren.GetActiveCamera()
    cam.Elevation(-15)
    cam.OrthogonalizeViewUp()
    win.Render()                            # untimed: set-up, first pass
    times = []
    for _ in range(frames):
        cam.Azimuth(360.0 / frames)
        t0 = time.perf_counter()
        win.Render()
        times.append((time.perf_counter() - t0) * 1e3)
    times.sort()
    med = times[len(times) // 2] if len(times) % 2 else \
        (times[len(times) // 2 - 1] + times[len(times) // 2]) / 2
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print('vtk %.2f %.2f %d %d' % (med, times[-1], rss, n))


main()
