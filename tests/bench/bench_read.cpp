// Reading .vdb files: splinevdb's readVdbFile (the structure check, then OpenVDB's reader) against
// OpenVDB's own io::File read of the same grids, in alternated runs of one process. Prints the
// medians, their ratio and the structure check alone.
// Usage: bench_read FILE.vdb [RUNS, default 7]
#include "BenchSupport.h"

#include <splinevdb/util/Heap.h>
#include <splinevdb/io/VdbFile.h>

#include "io/ParallelGridIo.h"
#include "io/VdbStructure.h"

#include <openvdb/io/File.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using benchsupport::median;
using benchsupport::seconds;

int main(int argc, char** argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: bench_read FILE.vdb [RUNS]\n");
        return 2;
    }
    const std::string path = argv[1];
    const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 7;
    splinevdb::useHugePageHeap(); // as the CLI does
    splinevdb::initialize();
    // The trees read are kept until the end, so that neither side pays for freeing the other's.
    std::vector<openvdb::GridPtrVec> keep;
    std::vector<double> ours, theirs, check;
    try {
        for (int r = 0; r < runs; ++r) {
            openvdb::FloatGrid::unregisterGrid(); // OpenVDB's own float grids and serial reader
            openvdb::FloatGrid::registerGrid();
            theirs.push_back(seconds([&] {
                openvdb::io::File file(path);
                file.open(/*delayLoad=*/false);
                openvdb::GridPtrVec grids;
                for (auto name = file.beginName(); name != file.endName(); ++name)
                    grids.push_back(file.readGrid(*name));
                file.close();
                keep.push_back(grids);
            }));
            splinevdb::detail::registerParallelFloatGridIo();
            ours.push_back(seconds([&] { keep.push_back(splinevdb::readGrids(path)); }));
            check.push_back(seconds([&] { splinevdb::detail::checkVdbStructure(path); }));
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_read: %s\n", e.what());
        return 1;
    }
    const double o = median(ours), t = median(theirs);
    std::printf("%s, median of %d alternated runs:\n", path.c_str(), runs);
    std::printf("  openvdb::io::File read:        %.3f s\n", t);
    std::printf("  splinevdb::readGrids:          %.3f s (structure check alone %.3f s)\n", o,
                median(check));
    std::printf("  readGrids / io::File:          %.2fx (goal <= 1.3)\n", o / t);
    std::fflush(stdout);
    std::_Exit(0);
}
