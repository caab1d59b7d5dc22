// MetaImage (.mha / .mhd) with a small header parser and zlib.
#include "ArrayDecode.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace splinevdb {

namespace {

std::string trim(const std::string& s)
{
    std::size_t a = 0, b = s.size();
    while (a < b && std::isspace((unsigned char)s[a])) ++a;
    while (b > a && std::isspace((unsigned char)s[b - 1])) --b;
    return s.substr(a, b - a);
}

std::vector<double> numbers(const std::string& path, const std::string& key, const std::string& value, std::size_t n)
{
    std::istringstream in(value);
    std::vector<double> v;
    std::string tok;
    while (in >> tok) {
        char* end = nullptr;
        const double x = std::strtod(tok.c_str(), &end);
        if (end == tok.c_str() || *end != '\0' || !std::isfinite(x))
            throw Error(path, key + " = " + value + ": '" + tok + "' is not a number: expected " + std::to_string(n)
                                  + " numbers");
        v.push_back(x);
    }
    if (v.size() != n)
        throw Error(path, key + " = " + value + ": found " + std::to_string(v.size()) + " numbers, expected "
                              + std::to_string(n));
    return v;
}

bool isTrue(const std::string& v)
{
    std::string s = v;
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s == "true" || s == "1" || s == "yes";
}

std::string readBytes(const std::string& path, std::uint64_t offset, std::uint64_t maxBytes)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open the MetaImage data file");
    in.seekg(std::streamoff(offset));
    std::string s;
    const std::uint64_t size = detail::fileSize(path);
    const std::uint64_t n = offset < size ? std::min(size - offset, maxBytes) : 0;
    s.resize(std::size_t(n));
    in.read(&s[0], std::streamsize(n));
    if (std::uint64_t(in.gcount()) != n) throw Error(path, "read failed: the file ended early");
    return s;
}

/// Inflates @a packed into exactly @a expected bytes. The output grows with what the stream
/// yields (doubling, from a few times the packed size), so a header that overstates the size
/// costs no more memory than the data delivers.
std::string inflateAll(const std::string& path, const std::string& packed, std::uint64_t expected)
{
    detail::checkDeflateCanHold(path, packed.size(), expected, "the compressed data",
                                "the header's DimSize and ElementType");
    std::string out;
    out.resize(std::size_t(std::min<std::uint64_t>(expected, 4 * std::uint64_t(packed.size()) + 65536)));
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 32) != Z_OK) throw Error(path, "cannot start zlib");
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(packed.data()));
    zs.avail_in = uInt(packed.size());
    int rc = Z_OK;
    std::uint64_t got = 0;
    while (rc == Z_OK && got < expected) {
        if (got == out.size()) out.resize(std::size_t(std::min<std::uint64_t>(expected, 2 * std::uint64_t(out.size()))));
        const std::uint64_t room = std::min<std::uint64_t>(out.size() - got, std::uint64_t(1) << 30);
        zs.next_out = reinterpret_cast<Bytef*>(&out[std::size_t(got)]);
        zs.avail_out = uInt(room);
        rc = inflate(&zs, Z_NO_FLUSH);
        got += room - zs.avail_out;
        if (rc == Z_BUF_ERROR && zs.avail_in == 0) break; // input exhausted before the stream ended
        if (rc == Z_BUF_ERROR) rc = Z_OK;
    }
    const std::string msg = zs.msg ? zs.msg : "";
    inflateEnd(&zs);
    if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR)
        throw Error(path, "corrupt compressed data (zlib: " + (msg.empty() ? std::to_string(rc) : msg) + ") after "
                              + std::to_string(got) + " of " + std::to_string(expected) + " bytes");
    if (got < expected)
        throw Error(path, "compressed data holds " + std::to_string(got) + " bytes, expected " + std::to_string(expected)
                              + " for the DimSize and ElementType of the header (truncated?)");
    out.resize(std::size_t(expected));
    return out;
}

DenseVolume readMetaImageImpl(const std::string& path, const VolumeSelect& sel,
                              openvdb::util::NullInterrupter* interrupter, std::optional<detail::RawPayload>* payload)
{
    const std::uint64_t size = detail::fileSize(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");

    std::map<std::string, std::string> kv;
    std::string line, dataFile;
    std::vector<std::string> list;
    std::uint64_t headerEnd = 0;
    int lineNo = 0;
    bool found = false;
    while (std::getline(in, line)) {
        ++lineNo;
        if (in.tellg() > 1 << 20) break;
        const std::string t = trim(line);
        if (t.empty()) continue;
        const std::size_t eq = t.find('=');
        if (eq == std::string::npos)
            throw Error(path, "header line " + std::to_string(lineNo) + " '" + t.substr(0, 60)
                                  + "' is not 'Key = Value': expected a MetaImage header ending with ElementDataFile");
        const std::string key = trim(t.substr(0, eq)), value = trim(t.substr(eq + 1));
        kv[key] = value;
        if (key == "ElementDataFile") {
            dataFile = value;
            headerEnd = std::uint64_t(in.tellg());
            found = true;
            break;
        }
    }
    if (!found)
        throw Error(path, "no ElementDataFile line in the header: expected a MetaImage (.mha/.mhd) file");

    auto need = [&](const char* key) -> const std::string& {
        auto it = kv.find(key);
        if (it == kv.end()) throw Error(path, std::string("the header has no ") + key + ": expected one");
        return it->second;
    };
    // A whole number in [lo, hi] (checked before any cast: a header may hold 1e300 or nan).
    auto integer = [&](const char* key, const std::string& value, double lo, double hi) {
        const double v = numbers(path, key, value, 1)[0];
        if (!(v >= lo && v <= hi) || v != std::floor(v))
            throw Error(path, std::string(key) + " = " + value + ": expected a whole number from " + std::to_string(std::int64_t(lo))
                                  + " to " + std::to_string(std::int64_t(hi)));
        return v;
    };
    const int ndims = int(integer("NDims", need("NDims"), 1, 16));
    if (ndims < 2 || ndims > 4)
        throw Error(path, "NDims = " + std::to_string(ndims) + " is not supported: expected 2, 3 or 4");
    const std::vector<double> dimSize = numbers(path, "DimSize", need("DimSize"), std::size_t(ndims));
    std::array<std::uint64_t, 4> n{{1, 1, 1, 1}};
    std::string sizes;
    for (int a = 0; a < ndims; ++a) {
        if (!(dimSize[a] >= 1) || dimSize[a] != std::floor(dimSize[a]) || dimSize[a] > 1e12)
            throw Error(path, "DimSize = " + kv["DimSize"] + ": expected positive integers");
        n[a] = std::uint64_t(dimSize[a]);
        sizes += (a ? " x " : "") + std::to_string(n[a]);
    }
    const std::uint64_t channels = kv.count("ElementNumberOfChannels")
                                       ? std::uint64_t(integer("ElementNumberOfChannels",
                                                               kv["ElementNumberOfChannels"], 1, 65536))
                                       : 1;
    if (channels < 1) throw Error(path, "ElementNumberOfChannels must be at least 1");

    static const std::map<std::string, ScalarType> types = {
        {"MET_UCHAR", ScalarType::U8},  {"MET_CHAR", ScalarType::I8},   {"MET_USHORT", ScalarType::U16},
        {"MET_SHORT", ScalarType::I16}, {"MET_UINT", ScalarType::U32},  {"MET_INT", ScalarType::I32},
        {"MET_FLOAT", ScalarType::F32}, {"MET_DOUBLE", ScalarType::F64}};
    const auto ti = types.find(need("ElementType"));
    if (ti == types.end())
        throw Error(path, "ElementType = " + kv["ElementType"]
                              + " is not supported: expected MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_UINT, "
                                "MET_INT, MET_FLOAT or MET_DOUBLE");
    const ScalarType type = ti->second;
    const std::size_t esize = scalarTypeSize(type);
    bool msb = false;
    if (kv.count("BinaryDataByteOrderMSB")) msb = isTrue(kv["BinaryDataByteOrderMSB"]);
    if (kv.count("ElementByteOrderMSB")) msb = isTrue(kv["ElementByteOrderMSB"]);
    const bool compressed = kv.count("CompressedData") && isTrue(kv["CompressedData"]);

    // Frame / channel selection.
    std::uint64_t frame = 0, channel = 0;
    if (ndims == 4) {
        if (!sel.frame)
            throw Error(path, "is 4-D: dimension 4 holds " + std::to_string(n[3]) + " frames (DimSize " + sizes
                                  + "): expected --frame N to pick one, 0 <= N < " + std::to_string(n[3]));
        if (*sel.frame >= n[3]) throw Error(path, "frame " + std::to_string(*sel.frame) + " is out of range: expected 0 <= N < " + std::to_string(n[3]));
        frame = *sel.frame;
    } else if (sel.frame) {
        throw Error(path, "is not 4-D (DimSize " + sizes + "): --frame applies to 4-D inputs only");
    }
    if (channels > 1) {
        if (!sel.channel)
            throw Error(path, "has " + std::to_string(channels) + " channels per voxel (ElementNumberOfChannels): "
                                  "expected --channel N to pick one, 0 <= N < " + std::to_string(channels));
        if (*sel.channel >= channels) throw Error(path, "channel " + std::to_string(*sel.channel) + " is out of range: expected 0 <= N < " + std::to_string(channels));
        channel = *sel.channel;
    } else if (sel.channel) {
        throw Error(path, "has one value per voxel: --channel applies to multi-channel inputs only");
    }

    std::uint64_t total = channels;
    for (int a = 0; a < 4; ++a) {
        if (total > (std::uint64_t(1) << 60) / n[a]) throw Error(path, "DimSize overflows 64 bits: the header is corrupt");
        total *= n[a];
    }
    checkVolumeFitsMemory(path, total, sizes);
    const std::uint64_t expected = total * esize;

    // The data bytes.
    const fs::path dir = fs::path(path).parent_path();
    std::string bytes;
    if (interrupter) interrupter->start(("reading " + path).c_str());
    auto finish = [&] { if (interrupter) interrupter->end(); };
    try {
        std::vector<std::string> files;
        std::uint64_t offset = 0;
        const std::string dfLower = [&] { std::string s = dataFile; std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); }); return s; }();
        if (dfLower == "local") {
            files.push_back(path);
            offset = headerEnd;
            if (kv.count("HeaderSize")) {
                const double hs = integer("HeaderSize", kv["HeaderSize"], -1, 1e18);
                if (hs == -1 && !compressed) offset = size >= expected ? size - expected : 0;
                else if (hs > 0) offset += std::uint64_t(hs);
            }
        } else if (dfLower.rfind("list", 0) == 0) {
            while (std::getline(in, line)) {
                const std::string t = trim(line);
                if (!t.empty()) files.push_back((dir / t).string());
            }
            if (files.empty()) throw Error(path, "ElementDataFile = LIST is followed by no file names");
        } else {
            if (dataFile.find('%') != std::string::npos)
                throw Error(path, "ElementDataFile = " + dataFile + ": file-name patterns are not supported: expected LOCAL, a file name or LIST");
            files.push_back((dir / dataFile).string());
            if (kv.count("HeaderSize")) {
                const double hs = integer("HeaderSize", kv["HeaderSize"], -1, 1e18);
                if (hs == -1 && !compressed) {
                    const std::uint64_t s = detail::fileSize(files[0]);
                    offset = s >= expected ? s - expected : 0;
                } else if (hs > 0) offset = std::uint64_t(hs);
            }
        }
        // A missing or unreadable data file is reported against the header that names it.
        for (const std::string& file : files) {
            if (file == path) continue;
            try {
                detail::fileSize(file);
            } catch (const Error& e) {
                throw Error(path, "ElementDataFile " + file + (e.what() + e.file().size()));
            }
        }
        if (payload) {
            *payload = std::nullopt;
            if (!compressed && files.size() == 1 && ndims <= 3 && channels == 1)
                *payload = detail::RawPayload{files[0], offset, type, msb ? Endian::Big : Endian::Little};
        }
        const std::uint64_t perFile = expected / files.size();
        for (std::size_t f = 0; !payload && f < files.size(); ++f) {
            const std::string& file = files[f];
            const std::uint64_t fsize = detail::fileSize(file);
            const std::uint64_t want = files.size() == 1 ? expected : perFile;
            if (compressed) {
                std::uint64_t packedLen = fsize;
                if (kv.count("CompressedDataSize") && files.size() == 1) {
                    const double cs = numbers(path, "CompressedDataSize", kv["CompressedDataSize"], 1)[0];
                    const std::uint64_t avail = fsize > offset ? fsize - offset : 0;
                    if (!(cs > 0) || cs > double(avail))
                        throw Error(path, "CompressedDataSize = " + kv["CompressedDataSize"] + " but the file holds "
                                              + std::to_string(avail) + " bytes after the header: expected a size in [1, "
                                              + std::to_string(avail) + "] (the file is truncated or the header is wrong)");
                    packedLen = std::uint64_t(cs);
                }
                std::string packed = readBytes(file, offset, packedLen);
                bytes += inflateAll(file, packed, want);
            } else {
                if (fsize < offset + want)
                    throw Error(file, "holds " + std::to_string(fsize > offset ? fsize - offset : 0) + " data bytes, expected "
                                          + std::to_string(want) + " (DimSize " + sizes + ", " + kv["ElementType"]
                                          + "): the file is truncated or the header is wrong");
                bytes += readBytes(file, offset, want);
            }
        }
        if (!payload && bytes.size() < expected)
            throw Error(path, "the data files hold " + std::to_string(bytes.size()) + " bytes, expected "
                                  + std::to_string(expected));
    } catch (...) {
        finish();
        throw;
    }
    finish();

    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = "metaimage";
    vol.sourceType = scalarTypeName(type);
    vol.dims = {{std::size_t(n[0]), std::size_t(n[1]), std::size_t(n[2])}};
    if (!payload) {
        vol.values.resize(vol.size());
        const unsigned char* src = reinterpret_cast<const unsigned char*>(bytes.data()) + frame * vol.size() * channels * esize;
        const Endian endian = msb ? Endian::Big : Endian::Little;
        if (channels == 1) {
            detail::decodeBuffer(path, src, vol.size(), type, endian, vol.values.data());
        } else {
            for (std::size_t v = 0; v < vol.size(); ++v)
                detail::decodeBuffer(path, src + (v * channels + channel) * esize, 1, type, endian, &vol.values[v]);
        }
    }

    VolumeGeometry& g = vol.geometry;
    const std::size_t nd = std::size_t(std::min(ndims, 3));
    std::string spacingKey = kv.count("ElementSpacing") ? "ElementSpacing" : kv.count("ElementSize") ? "ElementSize" : "";
    if (!spacingKey.empty()) {
        const std::vector<double> s = numbers(path, spacingKey, kv[spacingKey], std::size_t(ndims));
        for (std::size_t a = 0; a < nd; ++a) {
            if (!(s[a] > 0)) throw Error(path, spacingKey + " = " + kv[spacingKey] + ": expected values > 0");
            g.spacing[a] = s[a];
        }
    }
    for (const char* key : {"Offset", "Position", "Origin"})
        if (kv.count(key)) {
            const std::vector<double> o = numbers(path, key, kv[key], std::size_t(ndims));
            for (std::size_t a = 0; a < nd; ++a) g.origin[a] = o[a];
            break;
        }
    for (const char* key : {"TransformMatrix", "Rotation", "Orientation"})
        if (kv.count(key)) {
            const std::vector<double> m = numbers(path, key, kv[key], std::size_t(ndims * ndims));
            // MetaIO (as ITK reads it): the values list the direction of index axis 0, then axis 1, ...
            for (std::size_t c = 0; c < nd; ++c)
                for (std::size_t r = 0; r < nd; ++r) g.direction(r, c) = m[c * std::size_t(ndims) + r];
            break;
        }
    vol.space = "LPS"; // ITK / MetaIO physical space
    vol.units = "mm";
    return vol;
}

} // namespace

DenseVolume readMetaImage(const std::string& path, const VolumeSelect& sel, openvdb::util::NullInterrupter* interrupter)
{
    return readMetaImageImpl(path, sel, interrupter, nullptr);
}

DenseVolume detail::readMetaImageHeader(const std::string& path, const VolumeSelect& sel,
                                        std::optional<detail::RawPayload>& payload)
{
    return readMetaImageImpl(path, sel, nullptr, &payload);
}

} // namespace splinevdb
