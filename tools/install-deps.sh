#!/usr/bin/env bash
# Installs every Debian 12 package splinevdb needs to build, test and run its
# demo. The README and .ci/run both call this script; it is the single list.
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
PKGS=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git
  # clang + its runtimes: libFuzzer targets (tools/fuzz.sh)
  clang libclang-rt-14-dev
  # the sources' formatting (tools/format.sh, .clang-format)
  clang-format
  # core: OpenVDB 10 (its FindOpenVDB needs boost-iostreams), TBB, GLM, CLI11
  libopenvdb-dev libboost-iostreams-dev libtbb-dev libblosc-dev zlib1g-dev
  libglm-dev libcli11-dev
  # the XML part of VTK ImageData (.vti) input
  libexpat1-dev
  # JSON transfer-function files
  nlohmann-json3-dev
  # the Python module (pybind11 from Debian; Debian's interpreter and its headers) and its tests
  pybind11-dev python3-dev python3-pytest
  # images
  libopenimageio-dev openimageio-tools
  # medical formats
  libteem-dev libnifti2-dev libniftiio-dev libgdcm-dev
  # HDF5 input (the HDF5 C library) and NanoVDB output (headers, nanovdb_validate for the tests)
  libhdf5-dev libnanovdb-dev libnanovdb-tools
  # ITK's example images (MetaImage and NRRD with detached data; 6 MB) for reader tests
  insighttoolkit5-examples
  # tests and benchmarks
  googletest libgtest-dev libgmock-dev libbenchmark-dev
  # sort-last distributed rendering (splinevdb-mpi) and its tests: Open MPI
  openmpi-bin libopenmpi-dev
  # OpenVDB command-line tools (vdb_print, vdb_render, vdb_tool) for comparison tests
  libopenvdb-tools
  # measurement scripts: /usr/bin/time (peak RSS, tools/compare_vdb_render.sh), bc (tools/compare_skip.sh)
  time bc
  # python reference (scipy is the external reference for spline values), plots
  python3 python3-numpy python3-scipy python3-matplotlib python3-openvdb python3-openimageio
  python3-imageio python3-nibabel python3-pydicom
  # HDF5 and NetCDF-4 test files
  python3-h5py python3-netcdf4
)
if ! dpkg-query -W -f='${Status}\n' "${PKGS[@]}" 2>/dev/null | grep -qv '^install ok installed$' \
   && [ "$(dpkg-query -W -f='${Status}\n' "${PKGS[@]}" 2>/dev/null | wc -l)" -eq "${#PKGS[@]}" ]; then
  echo "install-deps: all ${#PKGS[@]} packages already installed"
  exit 0
fi
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${PKGS[@]}"
