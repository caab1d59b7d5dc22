#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang (-DSPLINEVDB_FUZZ=ON: ASan + UBSan +
# coverage on the whole library), writes small valid starting inputs, and runs every target for a
# bounded time. Crashes are saved in $build/artifacts and make the script fail.
# Usage: tools/fuzz.sh [seconds per target, default 20] [target names...]
#   build directory: $SPLINEVDB_FUZZ_BUILD_DIR or ./build-fuzz
#   SPLINEVDB_FUZZ_REPLAY="t1 t2": these targets only replay their inputs and corpus (-runs=0).
#   SPLINEVDB_FUZZ_RANDOM=N: the start of libFuzzer's random numbers (.ci/run sets 1, so that a
#   run on a fresh corpus mutates the same way each time; unset, every run explores anew)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/install-deps.sh"
build=${SPLINEVDB_FUZZ_BUILD_DIR:-$root/build-fuzz}
secs=${1:-20}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_npy_header fuzz_npz fuzz_metaimage fuzz_nrrd fuzz_nifti
                                     fuzz_dicom fuzz_vti fuzz_hdf5 fuzz_transfer_function fuzz_vdb)
export CCACHE_BASEDIR="$root" CCACHE_NOHASHDIR=1
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSPLINEVDB_FUZZ=ON -DSPLINEVDB_BUILD_TESTS=OFF -DSPLINEVDB_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"

inputs=$build/inputs
mkdir -p "$inputs" "$build/artifacts" "$build/corpus"
SPLINEVDB_VTI_FIXTURES="$root/tests/data/vti" /usr/bin/python3 - "$inputs" <<'PY'
import io, os, sys, gzip, zipfile
import numpy as np
d = sys.argv[1]
def put(sub, name, data):
    os.makedirs(os.path.join(d, sub), exist_ok=True)
    with open(os.path.join(d, sub, name), "wb") as f:
        f.write(data)
a = np.arange(24, dtype="<f4").reshape(2, 3, 4)
b = io.BytesIO(); np.save(b, a); put("fuzz_npy_header", "f4.npy", b.getvalue())
b = io.BytesIO(); np.save(b, np.asfortranarray(a.astype(">i2"))); put("fuzz_npy_header", "i2f.npy", b.getvalue())
for comp in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
    b = io.BytesIO()
    with zipfile.ZipFile(b, "w", comp) as z:
        x = io.BytesIO(); np.save(x, a); z.writestr("vol.npy", x.getvalue())
    put("fuzz_npz", "vol%d.npz" % comp, b.getvalue())
raw = a.tobytes()
put("fuzz_metaimage", "local.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementSpacing = 1 1 2\n"
    b"Offset = 0 0 0\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n" + raw)
put("fuzz_metaimage", "zlib.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nCompressedData = True\n"
    b"ElementType = MET_SHORT\nBinaryDataByteOrderMSB = False\nElementDataFile = LOCAL\n"
    + __import__("zlib").compress(a.astype("<i2").tobytes()))
put("fuzz_nrrd", "raw.nrrd", b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nspace: left-posterior-superior\n"
    b"space directions: (1,0,0) (0,1,0) (0,0,2)\nspace origin: (0,0,0)\nendian: little\nencoding: raw\n\n" + raw)
put("fuzz_nrrd", "gz.nrrd", b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nendian: little\nencoding: gzip\n\n"
    + gzip.compress(a.astype("<i2").tobytes()))
put("fuzz_nrrd", "ascii.nrrd", b"NRRD0001\ntype: float\ndimension: 3\nsizes: 2 2 1\nencoding: ascii\n\n1 2 3 4\n")
try:
    import nibabel as nib
    img = nib.Nifti1Image(a.transpose(2, 1, 0).copy(), np.diag([1, 1, 2, 1]))
    put("fuzz_nifti", "n1.nii", img.to_bytes())
    img2 = nib.Nifti2Image(a.astype(np.int16).transpose(2, 1, 0).copy(), np.eye(4))
    put("fuzz_nifti", "n2.nii", img2.to_bytes())
except Exception as e:
    print("fuzz: no nibabel inputs:", e)
try:
    import pydicom
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, ImplicitVRLittleEndian, generate_uid
    for name, ts, signed in (("dose.dcm", ExplicitVRLittleEndian, 0), ("ct.dcm", ImplicitVRLittleEndian, 1)):
        m = FileMetaDataset(); m.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.481.2"
        m.MediaStorageSOPInstanceUID = generate_uid(); m.TransferSyntaxUID = ts
        ds = Dataset(); ds.file_meta = m; ds.preamble = b"\0" * 128
        ds.SOPClassUID = m.MediaStorageSOPClassUID; ds.SOPInstanceUID = m.MediaStorageSOPInstanceUID
        ds.SeriesInstanceUID = generate_uid(); ds.Modality = "RTDOSE"
        ds.ImagePositionPatient = [-10, -20, 5]; ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
        ds.PixelSpacing = [1.5, 2]; ds.NumberOfFrames = 2; ds.GridFrameOffsetVector = [0, 2.5]
        ds.Rows = 3; ds.Columns = 4; ds.SamplesPerPixel = 1; ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = 16; ds.BitsStored = 12; ds.HighBit = 11; ds.PixelRepresentation = signed
        ds.RescaleSlope = 2; ds.RescaleIntercept = -100
        ds.ReferencedRTPlanSequence = [Dataset()]; ds.ReferencedRTPlanSequence[0].ReferencedSOPInstanceUID = generate_uid()
        ds.PixelData = (np.arange(24, dtype="<i2") - 12).astype("<u2" if not signed else "<i2").tobytes()
        b = io.BytesIO(); ds.save_as(b, write_like_original=False); put("fuzz_dicom", name, b.getvalue())
except Exception as e:
    print("fuzz: no pydicom inputs:", e)
# .vti: the files VTK writes (tests/data/vti), one per encoding, plus hand-written small ones.
src = os.environ.get("SPLINEVDB_VTI_FIXTURES", "")
if src and os.path.isdir(src):
    for name in sorted(os.listdir(src)):
        if name.endswith(".vti"):
            with open(os.path.join(src, name), "rb") as f:
                put("fuzz_vti", name, f.read())
put("fuzz_vti", "ascii.vti", b'<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">'
    b'<ImageData WholeExtent="0 1 0 1 0 0" Origin="0 0 0" Spacing="1 1 1" Direction="0 1 0 1 0 0 0 0 1"><Piece Extent="0 1 0 1 0 0">'
    b'<PointData><DataArray type="Float32" Name="a" format="ascii">1 2 3 4</DataArray></PointData></Piece></ImageData></VTKFile>')
import struct, zlib
blk = zlib.compress(a.astype("<i2").tobytes())
put("fuzz_vti", "zlib.vti", b'<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt32" compressor="vtkZLibDataCompressor">'
    b'<ImageData WholeExtent="0 3 0 2 0 1"><Piece Extent="0 3 0 2 0 1"><PointData><DataArray type="Int16" Name="a" format="appended" offset="0"/>'
    b'</PointData></Piece></ImageData><AppendedData encoding="raw">_' + struct.pack("<4I", 1, 48, 0, len(blk)) + blk + b'</AppendedData></VTKFile>')
# HDF5: small files written by h5py (contiguous, chunked + gzip + shuffle, big-endian, two datasets in groups).
try:
    import h5py
    p = os.path.join(d, "fuzz_hdf5"); os.makedirs(p, exist_ok=True)
    with h5py.File(os.path.join(p, "plain.h5"), "w", libver="earliest") as f:
        f.create_dataset("v", data=a)
    with h5py.File(os.path.join(p, "gzip.h5"), "w") as f:
        ds = f.create_dataset("g/v", data=a.astype("<i2"), chunks=(1, 3, 4), compression="gzip", shuffle=True)
        ds.attrs["spacing"] = [2.0, 1.0, 0.5]; ds.attrs["origin"] = [1.0, 2.0, 3.0]
    with h5py.File(os.path.join(p, "two.h5"), "w", libver="latest") as f:
        f.create_dataset("a/x", data=a.astype(">f8")); f.create_dataset("b/y", data=a.astype("u1"))
except Exception as e:
    print("fuzz: no h5py inputs:", e)
put("fuzz_transfer_function", "tf.csv", b"# value,r,g,b,a\nvalue,r,g,b,a\n0,0,0,0,0\n0.5,1,0.5,0,0.2\n1,1,1,1,1\n")
put("fuzz_transfer_function", "pv.json", b'[{"Name":"x","RGBPoints":[0,0,0,0, 1,1,1,1],"Points":[0,0,0.5,0, 1,1,0.5,0]}]')
try:
    import pyopenvdb as vdb
    g = vdb.FloatGrid(); g.name = "density"
    acc = g.getAccessor(); acc.setValueOn((0, 0, 0), 1.0); acc.setValueOn((9, -3, 2), 2.5)
    p = os.path.join(d, "fuzz_vdb"); os.makedirs(p, exist_ok=True)
    vdb.write(os.path.join(p, "float.vdb"), grids=[g])
    h = vdb.Vec3SGrid(); h.name = "v"; h.getAccessor().setValueOn((1, 2, 3), (1, 2, 3))
    vdb.write(os.path.join(p, "vec.vdb"), grids=[h, g])
    # The tree layouts the structure walk follows: half floats, bool leaves, a level set (mask-
    # compressed +-background inactive values), tiles and two root children.
    f = vdb.FloatGrid(); f.name = "half"; f.saveFloatAsHalf = True
    f.fill((0, 0, 0), (15, 15, 15), 0.5); f.getAccessor().setValueOn((5000, 1, 2), 3.0)
    f.getAccessor().setValueOff((20, 20, 20), -1.0)
    vdb.write(os.path.join(p, "half.vdb"), grids=[f])
    b = vdb.BoolGrid(); b.name = "mask"; b.getAccessor().setValueOn((3, 4, 5), True)
    vdb.write(os.path.join(p, "bool.vdb"), grids=[b, g])
    ls = vdb.createLevelSetSphere(radius=3.0, halfWidth=2.0); ls.name = "ls"
    vdb.write(os.path.join(p, "ls.vdb"), grids=[ls])
except Exception as e:
    print("fuzz: no openvdb inputs:", e)
PY

# Third-party leaks on the libraries' own error paths (see the file for each); everything else fails.
export LSAN_OPTIONS="suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0"
# Memory is judged by what a run touches (-rss_limit_mb), as on a real machine: OpenVDB sizes some
# buffers by lengths read from the file, and an allocation that cannot be satisfied must throw
# std::bad_alloc (reported as a clean error), as glibc does, instead of aborting under ASan.
export ASAN_OPTIONS="allocator_may_return_null=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
failed=0
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t" "$inputs/$t"
  # Inputs that once failed (tests/fuzz/regressions/TARGET/) are replayed with the others.
  regressions=()
  [ -d "$root/tests/fuzz/regressions/$t" ] && regressions=("$root/tests/fuzz/regressions/$t")
  log=$build/$t.log
  mode=(-max_total_time="$secs")
  case " ${SPLINEVDB_FUZZ_REPLAY:-} " in *" $t "*) mode=(-runs=0) ;; esac
  if "$build/tests/fuzz/$t" "$build/corpus/$t" "$inputs/$t" "${regressions[@]}" "${mode[@]}" -timeout=20 \
       ${SPLINEVDB_FUZZ_RANDOM:+-seed="$SPLINEVDB_FUZZ_RANDOM"} \
       -rss_limit_mb=2560 -malloc_limit_mb=1048576 -max_len=65536 -print_final_stats=1 \
       -artifact_prefix="$build/artifacts/$t-" >"$log" 2>&1; then
    status=ok
  else
    status=FAILED; failed=$((failed + 1))
  fi
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  if [ "${mode[0]}" = -runs=0 ]; then
    echo "fuzz: $t: $status, replayed its inputs and corpus only (log $log)"
  else
    echo "fuzz: $t: $status, ${execs:-?} executions in ${secs} s (log $log)"
  fi
  [ "$status" = ok ] || grep -m3 -E 'ERROR: (AddressSanitizer|libFuzzer)|runtime error|SUMMARY' "$log" || true
done
echo "fuzz: $(( ${#targets[@]} - failed )) passed, $failed failed"
[ "$failed" -eq 0 ]
