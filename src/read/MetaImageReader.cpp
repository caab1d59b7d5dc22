// MetaImage (.mha / .mhd) with a small header parser and zlib.
#include "ArrayDecode.h"

#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/util/Error.h>

#include <zlib.h>

#include <algorithm>
#include <array>
#include <optional>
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

std::vector<double> numbers(const std::string& path, const std::string& key,
                            const std::string& value, std::size_t n)
{
    std::istringstream in(value);
    std::vector<double> v;
    std::string tok;
    while (in >> tok) {
        char* end = nullptr;
        const double x = std::strtod(tok.c_str(), &end);
        if (end == tok.c_str() || *end != '\0' || !std::isfinite(x))
            throw Error(path, key + " = " + value + ": '" + tok + "' is not a number: expected "
                                  + std::to_string(n) + " numbers");
        v.push_back(x);
    }
    if (v.size() != n)
        throw Error(path, key + " = " + value + ": found " + std::to_string(v.size())
                              + " numbers, expected " + std::to_string(n));
    return v;
}

bool isTrue(const std::string& v)
{
    std::string s = v;
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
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
    out.resize(
        std::size_t(std::min<std::uint64_t>(expected, 4 * std::uint64_t(packed.size()) + 65536)));
    z_stream zs{};
    if (inflateInit2(&zs, 15 + 32) != Z_OK) throw Error(path, "cannot start zlib");
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(packed.data()));
    zs.avail_in = uInt(packed.size());
    int rc = Z_OK;
    std::uint64_t got = 0;
    while (rc == Z_OK && got < expected) {
        if (got == out.size())
            out.resize(
                std::size_t(std::min<std::uint64_t>(expected, 2 * std::uint64_t(out.size()))));
        const std::uint64_t room =
            std::min<std::uint64_t>(out.size() - got, std::uint64_t(1) << 30);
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
        throw Error(path, "corrupt compressed data (zlib: "
                              + (msg.empty() ? std::to_string(rc) : msg) + ") after "
                              + std::to_string(got) + " of " + std::to_string(expected) + " bytes");
    if (got < expected)
        throw Error(path, "compressed data holds " + std::to_string(got) + " bytes, expected "
                              + std::to_string(expected)
                              + " for the DimSize and ElementType of the header (truncated?)");
    out.resize(std::size_t(expected));
    return out;
}

/// The header's Key = Value lines up to ElementDataFile, and where the data starts.
struct MetaHeader {
    std::string path;
    std::map<std::string, std::string> kv;
    std::string dataFile;
    std::uint64_t headerEnd = 0; ///< byte offset after the ElementDataFile line

    bool has(const char* key) const { return kv.count(key) != 0; }
    std::string value(const std::string& key) const
    {
        auto it = kv.find(key);
        return it == kv.end() ? std::string() : it->second;
    }
    const std::string& need(const char* key) const
    {
        auto it = kv.find(key);
        if (it == kv.end())
            throw Error(path, std::string("the header has no ") + key + ": expected one");
        return it->second;
    }
    /// A whole number in [lo, hi] (checked before any cast: a header may hold 1e300 or nan).
    double integer(const char* key, const std::string& v, double lo, double hi) const
    {
        const double x = numbers(path, key, v, 1)[0];
        if (!(x >= lo && x <= hi) || x != std::floor(x))
            throw Error(path, std::string(key) + " = " + v + ": expected a whole number from "
                                  + std::to_string(std::int64_t(lo)) + " to "
                                  + std::to_string(std::int64_t(hi)));
        return x;
    }
};

/// Reads the header from @a in (left after the ElementDataFile line).
MetaHeader parseHeader(const std::string& path, std::ifstream& in)
{
    MetaHeader h;
    h.path = path;
    std::string line;
    int lineNo = 0;
    while (std::getline(in, line)) {
        ++lineNo;
        if (in.tellg() > 1 << 20) break;
        const std::string t = trim(line);
        if (t.empty()) continue;
        const std::size_t eq = t.find('=');
        if (eq == std::string::npos)
            throw Error(path, "header line " + std::to_string(lineNo) + " '" + t.substr(0, 60)
                                  + "' is not 'Key = Value': expected a MetaImage header ending "
                                    "with ElementDataFile");
        const std::string key = trim(t.substr(0, eq)), value = trim(t.substr(eq + 1));
        h.kv[key] = value;
        if (key == "ElementDataFile") {
            h.dataFile = value;
            h.headerEnd = std::uint64_t(in.tellg());
            return h;
        }
    }
    throw Error(path,
                "no ElementDataFile line in the header: expected a MetaImage (.mha/.mhd) file");
}

/// The array the header describes and the part of it the selection picks.
struct MetaLayout {
    int ndims = 3;
    std::array<std::uint64_t, 4> n{{1, 1, 1, 1}};
    std::string sizes; ///< "nx x ny x nz" for messages
    std::uint64_t channels = 1, frame = 0, channel = 0;
    ScalarType type = ScalarType::F32;
    std::size_t esize = 4;
    bool msb = false, compressed = false;
    std::uint64_t expected = 0; ///< bytes of the whole array
};

/// Picks the frame (4-D) and channel (multi-channel) of @a sel, checked against @a l.
void selectPart(const std::string& path, const VolumeSelect& sel, MetaLayout& l)
{
    if (l.ndims == 4) {
        if (!sel.frame)
            throw Error(path, "is 4-D: dimension 4 holds " + std::to_string(l.n[3])
                                  + " frames (DimSize " + l.sizes
                                  + "): expected --frame N to pick one, 0 <= N < "
                                  + std::to_string(l.n[3]));
        if (*sel.frame >= l.n[3])
            throw Error(path, "frame " + std::to_string(*sel.frame)
                                  + " is out of range: expected 0 <= N < "
                                  + std::to_string(l.n[3]));
        l.frame = *sel.frame;
    } else if (sel.frame) {
        throw Error(path,
                    "is not 4-D (DimSize " + l.sizes + "): --frame applies to 4-D inputs only");
    }
    if (l.channels > 1) {
        if (!sel.channel)
            throw Error(path, "has " + std::to_string(l.channels)
                                  + " channels per voxel (ElementNumberOfChannels): "
                                    "expected --channel N to pick one, 0 <= N < "
                                  + std::to_string(l.channels));
        if (*sel.channel >= l.channels)
            throw Error(path, "channel " + std::to_string(*sel.channel)
                                  + " is out of range: expected 0 <= N < "
                                  + std::to_string(l.channels));
        l.channel = *sel.channel;
    } else if (sel.channel) {
        throw Error(path,
                    "has one value per voxel: --channel applies to multi-channel inputs only");
    }
}

MetaLayout layoutOf(const MetaHeader& h, const VolumeSelect& sel)
{
    const std::string& path = h.path;
    MetaLayout l;
    l.ndims = int(h.integer("NDims", h.need("NDims"), 1, 16));
    if (l.ndims < 2 || l.ndims > 4)
        throw Error(path,
                    "NDims = " + std::to_string(l.ndims) + " is not supported: expected 2, 3 or 4");
    const std::vector<double> dimSize =
        numbers(path, "DimSize", h.need("DimSize"), std::size_t(l.ndims));
    for (int a = 0; a < l.ndims; ++a) {
        if (!(dimSize[a] >= 1) || dimSize[a] != std::floor(dimSize[a]) || dimSize[a] > 1e12)
            throw Error(path, "DimSize = " + h.value("DimSize") + ": expected positive integers");
        l.n[a] = std::uint64_t(dimSize[a]);
        l.sizes += (a ? " x " : "") + std::to_string(l.n[a]);
    }
    if (h.has("ElementNumberOfChannels"))
        l.channels = std::uint64_t(
            h.integer("ElementNumberOfChannels", h.value("ElementNumberOfChannels"), 1, 65536));
    if (l.channels < 1) throw Error(path, "ElementNumberOfChannels must be at least 1");

    static const std::map<std::string, ScalarType> types = {
        {"MET_UCHAR", ScalarType::U8},   {"MET_CHAR", ScalarType::I8},
        {"MET_USHORT", ScalarType::U16}, {"MET_SHORT", ScalarType::I16},
        {"MET_UINT", ScalarType::U32},   {"MET_INT", ScalarType::I32},
        {"MET_FLOAT", ScalarType::F32},  {"MET_DOUBLE", ScalarType::F64}};
    const auto ti = types.find(h.need("ElementType"));
    if (ti == types.end())
        throw Error(path, "ElementType = " + h.value("ElementType")
                              + " is not supported: expected MET_UCHAR, MET_CHAR, MET_USHORT, "
                                "MET_SHORT, MET_UINT, "
                                "MET_INT, MET_FLOAT or MET_DOUBLE");
    l.type = ti->second;
    l.esize = scalarTypeSize(l.type);
    if (h.has("BinaryDataByteOrderMSB")) l.msb = isTrue(h.value("BinaryDataByteOrderMSB"));
    if (h.has("ElementByteOrderMSB")) l.msb = isTrue(h.value("ElementByteOrderMSB"));
    l.compressed = h.has("CompressedData") && isTrue(h.value("CompressedData"));
    selectPart(path, sel, l);

    std::uint64_t total = l.channels;
    for (int a = 0; a < 4; ++a) {
        if (total > (std::uint64_t(1) << 60) / l.n[a])
            throw Error(path, "DimSize overflows 64 bits: the header is corrupt");
        total *= l.n[a];
    }
    checkVolumeFitsMemory(path, total, l.sizes);
    l.expected = total * l.esize;
    return l;
}

/// The data files and the offset of the data in the first (or only) one.
struct MetaData {
    std::vector<std::string> files;
    std::uint64_t offset = 0;
};

MetaData locateData(const MetaHeader& h, const MetaLayout& l, std::ifstream& in)
{
    const std::string& path = h.path;
    const std::string& dataFile = h.dataFile;
    const fs::path dir = fs::path(path).parent_path();
    MetaData d;
    std::string dfLower = dataFile;
    std::transform(dfLower.begin(), dfLower.end(), dfLower.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (dfLower == "local") {
        d.files.push_back(path);
        d.offset = h.headerEnd;
        if (h.has("HeaderSize")) {
            const double hs = h.integer("HeaderSize", h.value("HeaderSize"), -1, 1e18);
            const std::uint64_t size = detail::fileSize(path);
            if (hs == -1 && !l.compressed)
                d.offset = size >= l.expected ? size - l.expected : 0;
            else if (hs > 0)
                d.offset += std::uint64_t(hs);
        }
    } else if (dfLower.rfind("list", 0) == 0) {
        std::string line;
        while (std::getline(in, line)) {
            const std::string t = trim(line);
            if (!t.empty()) d.files.push_back((dir / t).string());
        }
        if (d.files.empty())
            throw Error(path, "ElementDataFile = LIST is followed by no file names");
    } else {
        if (dataFile.find('%') != std::string::npos)
            throw Error(path, "ElementDataFile = " + dataFile
                                  + ": file-name patterns are not supported: expected LOCAL, a "
                                    "file name or LIST");
        d.files.push_back((dir / dataFile).string());
        if (h.has("HeaderSize")) {
            const double hs = h.integer("HeaderSize", h.value("HeaderSize"), -1, 1e18);
            if (hs == -1 && !l.compressed) {
                const std::uint64_t s = detail::fileSize(d.files[0]);
                d.offset = s >= l.expected ? s - l.expected : 0;
            } else if (hs > 0)
                d.offset = std::uint64_t(hs);
        }
    }
    // A missing or unreadable data file is reported against the header that names it.
    for (const std::string& file : d.files) {
        if (file == path) continue;
        try {
            detail::fileSize(file);
        } catch (const Error& e) {
            throw Error(path, "ElementDataFile " + file + (e.what() + e.file().size()));
        }
    }
    return d;
}

/// The bytes of the whole array from the data files (inflated when compressed).
std::string readData(const MetaHeader& h, const MetaLayout& l, const MetaData& d)
{
    std::string bytes;
    const std::uint64_t perFile = l.expected / d.files.size();
    for (const std::string& file : d.files) {
        const std::uint64_t fsize = detail::fileSize(file);
        const std::uint64_t want = d.files.size() == 1 ? l.expected : perFile;
        if (l.compressed) {
            std::uint64_t packedLen = fsize;
            if (h.has("CompressedDataSize") && d.files.size() == 1) {
                const std::string cds = h.value("CompressedDataSize");
                const double cs = numbers(h.path, "CompressedDataSize", cds, 1)[0];
                const std::uint64_t avail = fsize > d.offset ? fsize - d.offset : 0;
                if (!(cs > 0) || cs > double(avail))
                    throw Error(h.path, "CompressedDataSize = " + cds + " but the file holds "
                                            + std::to_string(avail)
                                            + " bytes after the header: expected a size in [1, "
                                            + std::to_string(avail)
                                            + "] (the file is truncated or the header is wrong)");
                packedLen = std::uint64_t(cs);
            }
            std::string packed = readBytes(file, d.offset, packedLen);
            bytes += inflateAll(file, packed, want);
        } else {
            if (fsize < d.offset + want)
                throw Error(file, "holds " + std::to_string(fsize > d.offset ? fsize - d.offset : 0)
                                      + " data bytes, expected " + std::to_string(want)
                                      + " (DimSize " + l.sizes + ", " + h.value("ElementType")
                                      + "): the file is truncated or the header is wrong");
            bytes += readBytes(file, d.offset, want);
        }
    }
    if (bytes.size() < l.expected)
        throw Error(h.path, "the data files hold " + std::to_string(bytes.size())
                                + " bytes, expected " + std::to_string(l.expected));
    return bytes;
}

/// Spacing, origin and direction from the header (MetaIO's keys and their aliases).
void geometryFrom(const MetaHeader& h, int ndims, VolumeGeometry& g)
{
    const std::string& path = h.path;
    const std::size_t nd = std::size_t(std::min(ndims, 3));
    const std::string spacingKey = h.has("ElementSpacing") ? "ElementSpacing"
                                   : h.has("ElementSize")  ? "ElementSize"
                                                           : "";
    if (!spacingKey.empty()) {
        const std::vector<double> s =
            numbers(path, spacingKey, h.value(spacingKey), std::size_t(ndims));
        for (std::size_t a = 0; a < nd; ++a) {
            if (!(s[a] > 0))
                throw Error(path,
                            spacingKey + " = " + h.value(spacingKey) + ": expected values > 0");
            g.spacing[a] = s[a];
        }
    }
    for (const char* key : {"Offset", "Position", "Origin"})
        if (h.has(key)) {
            const std::vector<double> o = numbers(path, key, h.value(key), std::size_t(ndims));
            for (std::size_t a = 0; a < nd; ++a) g.origin[a] = o[a];
            break;
        }
    for (const char* key : {"TransformMatrix", "Rotation", "Orientation"})
        if (h.has(key)) {
            const std::vector<double> m =
                numbers(path, key, h.value(key), std::size_t(ndims * ndims));
            // MetaIO (as ITK reads it): the values list the direction of index axis 0, then axis 1,
            // ...
            for (std::size_t c = 0; c < nd; ++c)
                for (std::size_t r = 0; r < nd; ++r)
                    g.direction(r, c) = m[c * std::size_t(ndims) + r];
            break;
        }
}

DenseVolume readMetaImageImpl(const std::string& path, const VolumeSelect& sel,
                              openvdb::util::NullInterrupter* interrupter,
                              std::optional<detail::RawPayload>* payload)
{
    detail::fileSize(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    const MetaHeader h = parseHeader(path, in);
    const MetaLayout l = layoutOf(h, sel);

    std::string bytes;
    if (interrupter) interrupter->start(("reading " + path).c_str());
    auto finish = [&] {
        if (interrupter) interrupter->end();
    };
    try {
        const MetaData d = locateData(h, l, in);
        if (payload) {
            *payload = std::nullopt;
            if (!l.compressed && d.files.size() == 1 && l.ndims <= 3 && l.channels == 1)
                *payload = detail::RawPayload{d.files[0], d.offset, l.type,
                                              l.msb ? Endian::Big : Endian::Little};
        }
        if (!payload) bytes = readData(h, l, d); // a payload query reads no data
    } catch (...) {
        finish();
        throw;
    }
    finish();

    DenseVolume vol;
    vol.sourceFile = path;
    vol.sourceFormat = "metaimage";
    vol.sourceType = scalarTypeName(l.type);
    vol.dims = {{std::size_t(l.n[0]), std::size_t(l.n[1]), std::size_t(l.n[2])}};
    if (!payload) {
        vol.values.resize(vol.size());
        const unsigned char* src = reinterpret_cast<const unsigned char*>(bytes.data())
                                   + l.frame * vol.size() * l.channels * l.esize;
        const Endian endian = l.msb ? Endian::Big : Endian::Little;
        if (l.channels == 1) {
            detail::decodeBuffer(path, src, vol.size(), l.type, endian, vol.values.data());
        } else {
            for (std::size_t v = 0; v < vol.size(); ++v)
                detail::decodeBuffer(path, src + (v * l.channels + l.channel) * l.esize, 1, l.type,
                                     endian, &vol.values[v]);
        }
    }
    geometryFrom(h, l.ndims, vol.geometry);
    vol.space = "LPS"; // ITK / MetaIO physical space
    vol.units = "mm";
    return vol;
}

} // namespace

DenseVolume readMetaImage(const std::string& path, const VolumeSelect& sel,
                          openvdb::util::NullInterrupter* interrupter)
{
    return readMetaImageImpl(path, sel, interrupter, nullptr);
}

DenseVolume detail::readMetaImageHeader(const std::string& path, const VolumeSelect& sel,
                                        std::optional<detail::RawPayload>& payload)
{
    return readMetaImageImpl(path, sel, nullptr, &payload);
}

} // namespace splinevdb
