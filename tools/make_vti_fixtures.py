#!/usr/bin/python3
"""Writes the .vti test fixtures of tests/data/vti with VTK's own vtkXMLImageDataWriter, and
expected.txt: for each file, what VTK's vtkXMLImageDataReader reads back from it (every value of
the array, x fastest, and the world position of the eight corner points from VTK's
TransformIndexToPhysicalPoint). The tests compare splinevdb's reader with that, so the ground
truth comes from VTK, not from the reader under test.

Needs Debian's python3-vtk9 (only to regenerate the committed fixtures; the tests do not run it).
Usage: /usr/bin/python3 tools/make_vti_fixtures.py [OUTDIR]   (default tests/data/vti)
"""
import math
import os
import sys

import numpy as np
import vtk
from vtk.util import numpy_support as ns

OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "data", "vti")
os.makedirs(OUT, exist_ok=True)

EXTENT = (2, 6, -1, 2, 3, 5)  # 5 x 4 x 3 points, lower corner (2, -1, 3)
NX, NY, NZ = 5, 4, 3


def rotation(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = math.radians(degrees)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


ROTATED = rotation((1, 2, 3), 35.0)


def ramp(dtype):
    """Values of point (i, j, k), shape (nz, ny, nx) so that the flat array is x fastest."""
    k, j, i = np.meshgrid(np.arange(NZ), np.arange(NY), np.arange(NX), indexing="ij")
    b = (i + 7 * j + 31 * k).astype(np.int64)  # 0 .. 95
    dt = np.dtype(dtype)
    if dt == np.uint8: return (b * 2 + 3).astype(dt)
    if dt == np.int8: return (b - 60).astype(dt)
    if dt == np.uint16: return (b * 600 + 1).astype(dt)
    if dt == np.int16: return (b * 300 - 14000).astype(dt)
    if dt == np.uint32: return (b * 40000000 + 7).astype(dt)  # beyond 2^24: rounded in float
    if dt == np.int32: return (b * 100003 - 4000000).astype(dt)
    if dt == np.uint64: return (b.astype(np.uint64) * np.uint64(1 << 40) + np.uint64(9)).astype(dt)
    if dt == np.int64: return (b * (1 << 35) - (1 << 40)).astype(dt)
    if dt == np.float32: return (b * 0.37 - 11.3).astype(dt)
    return (b * 1.0e-3 + 1.0e6 / 3.0).astype(dt)


def image(direction=ROTATED, extent=EXTENT, origin=(1.5, -2.0, 3.25), spacing=(0.5, 1.25, 2.0)):
    im = vtk.vtkImageData()
    im.SetExtent(*extent)
    im.SetOrigin(*origin)
    im.SetSpacing(*spacing)
    im.SetDirectionMatrix(*[float(x) for x in np.asarray(direction).ravel()])
    return im


def add(im, name, values, point=True):
    a = ns.numpy_to_vtk(np.ascontiguousarray(values).reshape(-1, values.shape[-1] if values.ndim == 4 else 1), deep=1)
    a.SetName(name)
    (im.GetPointData() if point else im.GetCellData()).AddArray(a)


def write(name, im, mode, compress=False, header="UInt32", big=False, encode=False, block=96):
    w = vtk.vtkXMLImageDataWriter()
    w.SetInputData(im)
    {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary, "appended": w.SetDataModeToAppended}[mode]()
    w.SetEncodeAppendedData(1 if encode else 0)
    if compress:
        w.SetCompressorTypeToZLib()
        w.SetBlockSize(block)  # several blocks, the last one partial
    else:
        w.SetCompressorTypeToNone()
    (w.SetHeaderTypeToUInt64 if header == "UInt64" else w.SetHeaderTypeToUInt32)()
    (w.SetByteOrderToBigEndian if big else w.SetByteOrderToLittleEndian)()
    w.SetFileName(os.path.join(OUT, name))
    if not w.Write():
        raise SystemExit("vtkXMLImageDataWriter failed on " + name)


expected = []


def expect(name, array, component=0):
    """What VTK reads back from @a name: array @a array, one component, and the corner positions."""
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(os.path.join(OUT, name))
    r.Update()
    im = r.GetOutput()
    ext = im.GetExtent()
    a = im.GetPointData().GetArray(array)
    v = ns.vtk_to_numpy(a)
    if v.ndim == 2: v = v[:, component]
    dims = (ext[1] - ext[0] + 1, ext[3] - ext[2] + 1, ext[5] - ext[4] + 1)
    lines = ["file %s array %s component %d dims %d %d %d type %s" % (name, array, component, *dims, v.dtype.str[1:])]
    for k in (0, dims[2] - 1):
        for j in (0, dims[1] - 1):
            for i in (0, dims[0] - 1):
                p = [0.0, 0.0, 0.0]
                im.TransformIndexToPhysicalPoint(i + ext[0], j + ext[2], k + ext[4], p)
                lines.append("world %d %d %d %.17g %.17g %.17g" % (i, j, k, *p))
    lines.append("values " + " ".join(repr(float(x)) if v.dtype.kind == "f" else str(int(x)) for x in v))
    expected.extend(lines + ["end"])


# Every encoding x compression, several types and both header types, the rotated Direction and the offset extent.
cases = [
    ("ascii_f32.vti", "float32", "ascii", False, "UInt32", False, False),
    ("ascii_i64.vti", "int64", "ascii", False, "UInt32", False, False),
    ("binary_i16.vti", "int16", "binary", False, "UInt32", False, False),
    ("binary_u8_zlib_h64.vti", "uint8", "binary", True, "UInt64", False, False),
    ("binary_f64_zlib.vti", "float64", "binary", True, "UInt32", False, False),
    ("binary_u64_h64.vti", "uint64", "binary", False, "UInt64", False, False),
    ("raw_f64_h64.vti", "float64", "appended", False, "UInt64", False, False),
    ("raw_i32_zlib.vti", "int32", "appended", True, "UInt32", False, False),
    ("raw_i8.vti", "int8", "appended", False, "UInt32", False, False),
    ("base64_u16.vti", "uint16", "appended", False, "UInt32", False, True),
    ("base64_f32_zlib_h64.vti", "float32", "appended", True, "UInt64", False, True),
    ("base64_u32_h64.vti", "uint32", "appended", False, "UInt64", False, True),
    ("be_raw_f32_h64.vti", "float32", "appended", False, "UInt64", True, False),
    ("be_binary_i16_zlib.vti", "int16", "binary", True, "UInt32", True, False),
    ("be_base64_i64_zlib_h64.vti", "int64", "appended", True, "UInt64", True, True),
    ("be_ascii_u16.vti", "uint16", "ascii", False, "UInt32", True, False),
]
for name, dt, mode, comp, header, big, enc in cases:
    im = image()
    add(im, "density", ramp(dt))
    write(name, im, mode, comp, header, big, enc)
    expect(name, "density")

# Identity direction, extent from 0: the plain layout, and the one convert streams (raw appended, uncompressed).
im = image(direction=np.eye(3), extent=(0, NX - 1, 0, NY - 1, 0, NZ - 1), origin=(0, 0, 0), spacing=(1, 1, 1))
add(im, "density", ramp("float32"))
write("plain_raw_f32.vti", im, "appended")
expect("plain_raw_f32.vti", "density")

# Several point arrays (one of three components) and a cell array, appended zlib.
im = image()
add(im, "density", ramp("float32"))
add(im, "temperature", ramp("int16"))
vel = np.stack([ramp("float32"), ramp("float32") * 2 + 1, -ramp("float32")], axis=-1)
add(im, "velocity", vel)
add(im, "pressure", np.arange((NX - 1) * (NY - 1) * (NZ - 1), dtype=np.float32).reshape(NZ - 1, NY - 1, NX - 1), point=False)
write("multi.vti", im, "appended", True, "UInt32", False, False, block=128)
expect("multi.vti", "temperature")
expect("multi.vti", "velocity", component=1)

# Cell data only.
im = image()
add(im, "pressure", np.arange((NX - 1) * (NY - 1) * (NZ - 1), dtype=np.float32).reshape(NZ - 1, NY - 1, NX - 1), point=False)
write("cells_only.vti", im, "binary")

with open(os.path.join(OUT, "expected.txt"), "w") as f:
    f.write("# What VTK %s's vtkXMLImageDataReader reads from these files (tools/make_vti_fixtures.py).\n"
            % vtk.vtkVersion.GetVTKVersion())
    f.write("\n".join(expected) + "\n")
print("wrote %d files to %s" % (len(cases) + 3, OUT))
