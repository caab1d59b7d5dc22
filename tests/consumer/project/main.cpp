// A user's program: builds a grid, its B-spline coefficients, and checks that the
// interpolating spline returns the data at a voxel centre; with an argument, also writes a PNG
// there (the installed OpenImageIO plugin must load from the install tree); with a second, lists
// the DICOM series of that directory (the installed GDCM plugin must load too); with a third,
// writes the grid to that .vdb file and reads it back.
#include <splinevdb/coeff/SparseCoefficients.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/write/ImageWriter.h>
#include <splinevdb/Version.h>

#include <cmath>
#include <cstdio>
#include <cstring>

int main(int argc, char** argv)
{
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(0.0f);
    auto acc = grid->getAccessor();
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j)
            for (int k = 0; k < 6; ++k) acc.setValue(openvdb::Coord(i, j, k), float(i * j + k));
    auto coeffs = splinevdb::buildCoefficients(*grid);
    splinevdb::Sampler s(*grid, coeffs.get(), splinevdb::Filter::BSplineInterp,
                         splinevdb::Gradient::Analytic);
    const float v = s.value(openvdb::Vec3d(2, 3, 4));
    std::printf("splinevdb %s: value %g (expected 10)\n", SPLINEVDB_VERSION, v);
    if (std::abs(v - 10.0f) > 1e-4f) return 1;
    std::printf("interpolation ok\n");
    if (argc > 1) {
        splinevdb::RenderImage img;
        img.resize(4, 3, false, false);
        for (std::size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = 0.5f;
        splinevdb::writeImage(argv[1], img);
        if (splinevdb::readImageRGBA(argv[1]).width != 4) return 1;
        std::printf("image ok\n");
    }
    if (argc > 2) {
        // An empty directory: GDCM's reader (in the plugin) says it holds no DICOM files.
        try {
            splinevdb::listDicomSeries(argv[2]);
        } catch (const splinevdb::Error& e) {
            if (!std::strstr(e.what(), "holds no readable DICOM image files")) {
                std::printf("DICOM reader failed: %s\n", e.what());
                return 1;
            }
            std::printf("dicom ok\n");
        }
    }
    if (argc > 3) {
        splinevdb::writeGridsAtomic(argv[3], {grid});
        const auto back = splinevdb::selectFloatGrid(splinevdb::readGrids(argv[3]), "", argv[3]);
        if (back->activeVoxelCount() != grid->activeVoxelCount()) return 1;
        std::printf("vdb ok\n");
    }
    return 0;
}
