// NanoVDB output through nanovdb::openToNanoVDB and nanovdb::io (see NanoVdbWriter.h).
#include <splinevdb/write/NanoVdbWriter.h>
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/write/GridFile.h>
#include <splinevdb/util/Error.h>

#include <openvdb/tools/Count.h>

#include <nanovdb/util/IO.h>
#include <nanovdb/util/OpenToNanoVDB.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace splinevdb {

NanoVdbPrecision parseNanoVdbPrecision(const std::string& name)
{
    if (name == "float") return NanoVdbPrecision::Float;
    if (name == "fp16") return NanoVdbPrecision::Fp16;
    if (name == "fpn") return NanoVdbPrecision::FpN;
    throw Error("unknown NanoVDB precision '" + name + "': expected float, fp16 or fpn");
}

const char* nanoVdbPrecisionName(NanoVdbPrecision p)
{
    return p == NanoVdbPrecision::Float ? "float" : p == NanoVdbPrecision::Fp16 ? "fp16" : "fpn";
}

void writeNanoVdbAtomic(const std::string& path, const std::vector<openvdb::FloatGrid::ConstPtr>& grids,
                        const NanoVdbOptions& opt, openvdb::util::NullInterrupter* interrupter)
{
    initialize();
    if (opt.precision == NanoVdbPrecision::FpN && !(opt.tolerance > 0.0 && opt.tolerance < 1.0))
        throw Error(path, "NanoVDB fpn tolerance " + std::to_string(opt.tolerance)
                              + ": expected a tolerance relative to the value range between 0 and 1, e.g. 1e-3");
    std::vector<nanovdb::GridHandle<nanovdb::HostBuffer>> handles;
    for (const openvdb::FloatGrid::ConstPtr& g : grids) {
        if (!g) throw Error(path, "null grid in the list of grids to write");
        switch (opt.precision) {
        case NanoVdbPrecision::Float:
            handles.push_back(nanovdb::openToNanoVDB(*g));
            break;
        case NanoVdbPrecision::Fp16:
            handles.push_back(nanovdb::openToNanoVDB<nanovdb::HostBuffer, openvdb::FloatTree, nanovdb::Fp16>(*g));
            break;
        case NanoVdbPrecision::FpN: {
            double lo = g->background(), hi = lo;
            if (g->activeVoxelCount() > 0) {
                const auto mm = openvdb::tools::minMax(g->tree());
                lo = std::min(lo, double(mm.min())), hi = std::max(hi, double(mm.max()));
            }
            nanovdb::OpenToNanoVDB<float, nanovdb::FpN, nanovdb::AbsDiff> convert;
            // A constant grid has range 0: any positive tolerance then keeps it exactly (1 bit per leaf).
            convert.oracle().setTolerance(float(std::max(opt.tolerance * (hi - lo), 1e-30)));
            handles.push_back(convert(*g));
            break;
        }
        }
        if (interrupter && interrupter->wasInterrupted()) throw Error(path, "interrupted: nothing written");
    }
    writeFileAtomic(path, [&](std::ostream& os) { nanovdb::io::writeGrids(os, handles); }, interrupter);
}

} // namespace splinevdb
