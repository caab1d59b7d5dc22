// TIFF stacks: one multi-page file, or a directory / glob of slices in natural order, read through
// the OpenImageIO plugin (src/plugin/ImagePlugin.h, TiffStackReaderOiio.cpp).
#include "ArrayDecode.h"
#include "../plugin/ImagePlugin.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <glob.h>

namespace fs = std::filesystem;

namespace splinevdb {

namespace {

/// "a2" < "a10": digit runs compare by value.
bool naturalLess(const std::string& a, const std::string& b)
{
    std::size_t i = 0, j = 0;
    while (i < a.size() && j < b.size()) {
        if (std::isdigit((unsigned char)a[i]) && std::isdigit((unsigned char)b[j])) {
            std::size_t i2 = i, j2 = j;
            while (i2 < a.size() && std::isdigit((unsigned char)a[i2])) ++i2;
            while (j2 < b.size() && std::isdigit((unsigned char)b[j2])) ++j2;
            std::string x = a.substr(i, i2 - i), y = b.substr(j, j2 - j);
            x.erase(0, std::min(x.find_first_not_of('0'), x.size()));
            y.erase(0, std::min(y.find_first_not_of('0'), y.size()));
            if (x.size() != y.size()) return x.size() < y.size();
            if (x != y) return x < y;
            i = i2, j = j2;
        } else {
            if (a[i] != b[j]) return a[i] < b[j];
            ++i, ++j;
        }
    }
    return a.size() - i < b.size() - j;
}

bool isTiffName(const std::string& p)
{
    std::string e = fs::path(p).extension().string();
    std::transform(e.begin(), e.end(), e.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return e == ".tif" || e == ".tiff";
}

} // namespace

std::vector<std::string> tiffStackFiles(const std::string& path)
{
    std::vector<std::string> files;
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        for (const auto& e : fs::directory_iterator(path, ec))
            if (e.is_regular_file() && isTiffName(e.path().string()))
                files.push_back(e.path().string());
        if (files.empty())
            throw Error(path,
                        "directory holds no .tif/.tiff files: expected a stack of TIFF slices");
    } else if (path.find_first_of("*?[") != std::string::npos) {
        glob_t g{};
        if (::glob(path.c_str(), 0, nullptr, &g) == 0)
            for (std::size_t n = 0; n < g.gl_pathc; ++n) files.push_back(g.gl_pathv[n]);
        ::globfree(&g);
        if (files.empty()) throw Error(path, "the pattern matches no file: expected TIFF slices");
    } else {
        files.push_back(path);
    }
    std::sort(files.begin(), files.end(), naturalLess);
    return files;
}

void detail::readTiffSlices(const std::string& path, const VolumeSelect& sel,
                            openvdb::util::NullInterrupter* interrupter, DenseVolume& vol,
                            const std::function<void(const float*, std::size_t)>& slice)
{
    imagePlugin().readTiffSlices(path, sel, interrupter, vol, slice);
}

DenseVolume readTiffStack(const std::string& path, const VolumeSelect& sel,
                          openvdb::util::NullInterrupter* interrupter)
{
    DenseVolume vol;
    detail::readTiffSlices(path, sel, interrupter, vol, [&vol](const float* v, std::size_t) {
        vol.values.insert(vol.values.end(), v, v + vol.dims[0] * vol.dims[1]);
    });
    return vol;
}

} // namespace splinevdb
