// The DICOM structure walk (see DicomHeader.h): element by element, nothing trusted.
#include "DicomHeader.h"

#include <gdcmDict.h>
#include <gdcmDicts.h>
#include <gdcmGlobal.h>
#include <gdcmTag.h>
#include <gdcmTransferSyntax.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace splinevdb {
namespace detail {
namespace dicom {

namespace {

namespace fs = std::filesystem;

/// Decoded (encapsulated) pixel data may be at most this much larger than its fragments, plus
/// kDecodeSlack: above JPEG-LS/JPEG 2000 on smooth images (a few hundred to one), far below a
/// header claiming gigabytes over a few kilobytes of fragments.
constexpr std::uint64_t kDecodeRatio = 4096;
constexpr std::uint64_t kDecodeSlack = std::uint64_t(64) << 20;
/// Sequences nest at most this deep (real files: 3 or 4).
constexpr int kMaxDepth = 16;

/// A problem found while walking a file's header.
struct Bad {
    std::string why;
};

std::string tagText(std::uint16_t g, std::uint16_t e)
{
    char b[16];
    std::snprintf(b, sizeof b, "(%04x,%04x)", g, e);
    return b;
}

std::string trimValue(std::string s)
{
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    std::size_t a = 0;
    while (a < s.size() && s[a] == ' ') ++a;
    return s.substr(a);
}

/// A DS/IS value ("1.5\2\-3"): its numbers; throws Bad when one is not a finite number.
std::vector<double> numbers(const std::string& value, const char* name)
{
    std::vector<double> out;
    std::string v = trimValue(value);
    if (v.empty()) return out;
    std::size_t start = 0;
    while (true) {
        const std::size_t end = v.find('\\', start);
        const std::string item =
            trimValue(v.substr(start, end == std::string::npos ? std::string::npos : end - start));
        char* stop = nullptr;
        const double x = std::strtod(item.c_str(), &stop);
        if (item.empty() || stop != item.c_str() + item.size() || !std::isfinite(x))
            throw Bad{std::string(name) + " '" + value + "' is not a list of numbers"};
        out.push_back(x);
        if (end == std::string::npos) break;
        start = end + 1;
    }
    return out;
}

bool longLengthVr(const char* vr)
{
    static const char* const kLong[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ",
                                        "SV", "UC", "UN", "UR", "UT", "UV"};
    for (const char* l : kLong)
        if (vr[0] == l[0] && vr[1] == l[1]) return true;
    return false;
}

bool knownVr(const char* vr)
{
    static const char* const kAll[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL",
                                       "IS", "LO", "LT", "OB", "OD", "OF", "OL", "OV", "OW",
                                       "PN", "SH", "SL", "SQ", "SS", "ST", "SV", "TM", "UC",
                                       "UI", "UL", "UN", "UR", "US", "UT", "UV"};
    for (const char* l : kAll)
        if (vr[0] == l[0] && vr[1] == l[1]) return true;
    return false;
}

/// Walks the element structure of one file without trusting any length: each element, item and
/// fragment must lie inside its parent, sequences nest at most kMaxDepth deep, and the values the
/// volume needs are read (at most a few kilobytes each).
class Walker
{
public:
    Walker(std::istream& in, std::uint64_t size) : in_(in), size_(size) {}

    Header run()
    {
        h_.fileSize = size_;
        std::uint64_t pos = 0;
        char head[132];
        if (size_ >= 132 && read(0, head, 132) && std::memcmp(head + 128, "DICM", 4) == 0)
            pos = 132;
        // File meta information: explicit VR little endian, group 0002.
        bool meta = false;
        while (pos + 8 <= size_) {
            unsigned char t[4];
            readAt(pos, t, 4);
            const std::uint16_t g = std::uint16_t(t[0] | t[1] << 8);
            if (g != 0x0002) break;
            meta = true;
            explicit_ = true, big_ = false;
            pos = element(pos, size_, 0, true);
        }
        if (pos == 132 && !meta)
            throw Bad{"has the DICM marker but no file meta information (group 0002)"};
        if (meta) {
            const std::string ts = h_.transferSyntax;
            if (ts.empty()) throw Bad{"has no TransferSyntaxUID (0002,0010)"};
            if (ts == "1.2.840.10008.1.2")
                explicit_ = false, big_ = false;
            else if (ts == "1.2.840.10008.1.2.2")
                explicit_ = true, big_ = true;
            else if (ts == "1.2.840.10008.1.2.1.99")
                throw Bad{
                    "uses the deflated transfer syntax 1.2.840.10008.1.2.1.99: not supported"};
            else
                explicit_ = true, big_ = false;
        } else {
            guessSyntax(pos);
            h_.transferSyntax = !explicit_ ? "1.2.840.10008.1.2"
                                : big_     ? "1.2.840.10008.1.2.2"
                                           : "1.2.840.10008.1.2.1";
        }
        h_.explicitVr = explicit_, h_.bigEndian = big_;
        if (pos >= size_) throw Bad{"holds no data set after its file meta information"};
        dataset(pos, size_, 0, false);
        return h_;
    }

private:
    std::istream& in_;
    std::uint64_t size_;
    bool explicit_ = true, big_ = false;
    Header h_;

    bool read(std::uint64_t at, char* out, std::size_t n)
    {
        in_.clear();
        in_.seekg(std::streamoff(at));
        in_.read(out, std::streamsize(n));
        return std::size_t(in_.gcount()) == n;
    }
    void readAt(std::uint64_t at, unsigned char* out, std::size_t n)
    {
        if (at + n > size_ || !read(at, reinterpret_cast<char*>(out), n))
            throw Bad{"ends inside an element header at byte " + std::to_string(at)};
    }
    std::uint16_t u16(const unsigned char* p, bool big) const
    {
        return big ? std::uint16_t(p[0] << 8 | p[1]) : std::uint16_t(p[1] << 8 | p[0]);
    }
    std::uint32_t u32(const unsigned char* p, bool big) const
    {
        return big ? std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16
                         | std::uint32_t(p[2]) << 8 | p[3]
                   : std::uint32_t(p[3]) << 24 | std::uint32_t(p[2]) << 16
                         | std::uint32_t(p[1]) << 8 | p[0];
    }

    /// No file meta: tell implicit from explicit VR and the byte order from the first element.
    void guessSyntax(std::uint64_t pos)
    {
        unsigned char t[6];
        readAt(pos, t, 6);
        // groups of a data set start below 0x0100 (0008, 0010...)
        const bool little = t[1] == 0 && t[0] != 0;
        const bool big = t[0] == 0 && t[1] != 0;
        if (!little && !big)
            throw Bad{"is not a DICOM file (no DICM marker and no recognisable first element)"};
        const char vr[2] = {char(t[4]), char(t[5])};
        explicit_ =
            std::isupper((unsigned char)vr[0]) && std::isupper((unsigned char)vr[1]) && knownVr(vr);
        big_ = big;
        if (big_ && !explicit_) throw Bad{"is implicit VR big endian: not a DICOM transfer syntax"};
    }

    /// The data set in [pos, end): elements until end (or an item delimiter in an undefined-length
    /// item).
    std::uint64_t dataset(std::uint64_t pos, std::uint64_t end, int depth, bool inItem)
    {
        while (pos < end) {
            if (pos + 8 > end)
                throw Bad{"has " + std::to_string(end - pos) + " stray bytes at byte "
                          + std::to_string(pos)};
            unsigned char t[8];
            readAt(pos, t, 8);
            const std::uint16_t g = u16(t, big_), e = u16(t + 2, big_);
            if (g == 0xfffe) {
                if (inItem && e == 0xe00d) return pos + 8;
                throw Bad{"has a misplaced item tag " + tagText(g, e) + " at byte "
                          + std::to_string(pos)};
            }
            pos = element(pos, end, depth, false);
        }
        // An undefined-length item ends with its delimiter, also inside a defined-length sequence.
        if (inItem) throw Bad{"has a sequence item without an item delimiter (fffe,e00d)"};
        return pos;
    }

    /// One element at @a pos inside a parent ending at @a end; returns the position after it.
    std::uint64_t element(std::uint64_t pos, std::uint64_t end, int depth, bool meta)
    {
        unsigned char t[12];
        readAt(pos, t, 8);
        const bool big = meta ? false : big_;
        const bool expl = meta ? true : explicit_;
        const std::uint16_t g = u16(t, big), e = u16(t + 2, big);
        char vr[3] = {0, 0, 0};
        std::uint64_t len;
        std::uint64_t value;
        if (expl) {
            vr[0] = char(t[4]), vr[1] = char(t[5]);
            if (!knownVr(vr))
                throw Bad{"element " + tagText(g, e) + " at byte " + std::to_string(pos)
                          + " has an invalid VR"};
            if (longLengthVr(vr)) {
                readAt(pos, t, 12);
                len = u32(t + 8, big);
                value = pos + 12;
            } else {
                len = u16(t + 6, big);
                value = pos + 8;
            }
        } else {
            len = u32(t + 4, big);
            value = pos + 8;
            const gdcm::DictEntry& de =
                gdcm::Global::GetInstance().GetDicts().GetDictEntry(gdcm::Tag(g, e));
            // Implicit VR: a sequence by the dictionary, or any undefined length but the pixel
            // data's.
            if (de.GetVR() == gdcm::VR::SQ || (len == 0xffffffffu && !(g == 0x7fe0 && e == 0x0010)))
                vr[0] = 'S', vr[1] = 'Q';
        }
        const bool undefined = len == 0xffffffffu;
        const bool isPixelData = g == 0x7fe0 && e == 0x0010 && depth == 0;
        const bool sq = vr[0] == 'S' && vr[1] == 'Q';
        const bool un = vr[0] == 'U' && vr[1] == 'N';
        if (undefined && !sq && !un && !isPixelData)
            throw Bad{"element " + tagText(g, e) + " at byte " + std::to_string(pos)
                      + " has an undefined length"};
        if (!undefined && value + len > end)
            throw Bad{"element " + tagText(g, e) + " at byte " + std::to_string(pos) + " claims "
                      + std::to_string(len) + " bytes, past the end of "
                      + (end == size_ ? "the file" : "its sequence item")
                      + " (the file is truncated or corrupt)"};
        if (depth == 0 && !meta && (g == 0x5200 && (e == 0x9229 || e == 0x9230)))
            h_.functionalGroups = true;
        if (isPixelData) return pixelData(value, len, end, vr);
        if (g == 0x7fe0 && (e == 0x0008 || e == 0x0009) && depth == 0) h_.floatPixelData = true;
        if (sq || (un && undefined)) {
            if (depth + 1 > kMaxDepth)
                throw Bad{"nests sequences more than " + std::to_string(kMaxDepth) + " deep"};
            // An undefined-length UN is a sequence in implicit VR little endian.
            const bool saveExplicit = explicit_, saveBig = big_;
            if (un) explicit_ = false, big_ = false;
            const std::uint64_t after =
                sequence(value, undefined ? end : value + len, undefined, depth + 1);
            explicit_ = saveExplicit, big_ = saveBig;
            return after;
        }
        if (depth == 0 || meta) take(g, e, value, len, big);
        return value + len;
    }

    /// Items of a sequence whose value starts at @a pos; returns the position after it.
    std::uint64_t sequence(std::uint64_t pos, std::uint64_t end, bool undefined, int depth)
    {
        while (pos < end) {
            unsigned char t[8];
            if (pos + 8 > end) throw Bad{"ends inside a sequence at byte " + std::to_string(pos)};
            readAt(pos, t, 8);
            const std::uint16_t g = u16(t, big_), e = u16(t + 2, big_);
            const std::uint32_t len = u32(t + 4, big_);
            if (g == 0xfffe && e == 0xe0dd && undefined) return pos + 8;
            if (g != 0xfffe || e != 0xe000)
                throw Bad{"has " + tagText(g, e) + " where a sequence item was expected at byte "
                          + std::to_string(pos)};
            if (len == 0xffffffffu) {
                pos = dataset(pos + 8, end, depth, true);
            } else {
                if (pos + 8 + len > end)
                    throw Bad{"has a sequence item past the end of its sequence at byte "
                              + std::to_string(pos)};
                dataset(pos + 8, pos + 8 + len, depth, false);
                pos += 8 + std::uint64_t(len);
            }
        }
        if (undefined) throw Bad{"ends inside a sequence (no sequence delimiter)"};
        return pos;
    }

    std::uint64_t pixelData(std::uint64_t value, std::uint64_t len, std::uint64_t end,
                            const char* vr)
    {
        h_.pixelData = true;
        if (len != 0xffffffffu) {
            h_.pixelBytes = len;
            return value + len;
        }
        if (vr[0] && !(vr[0] == 'O' && (vr[1] == 'B' || vr[1] == 'W')))
            throw Bad{"has encapsulated pixel data of VR " + std::string(vr) + ": expected OB"};
        h_.encapsulated = true;
        // Items: the basic offset table, then the fragments, then a sequence delimiter.
        std::uint64_t p = value;
        std::size_t items = 0;
        while (true) {
            unsigned char t[8];
            if (p + 8 > end)
                throw Bad{"pixel data ends without a sequence delimiter (the file is truncated)"};
            readAt(p, t, 8);
            const std::uint16_t g = u16(t, big_), e = u16(t + 2, big_);
            const std::uint32_t l = u32(t + 4, big_);
            if (g == 0xfffe && e == 0xe0dd) return p + 8;
            if (g != 0xfffe || e != 0xe000 || l == 0xffffffffu)
                throw Bad{"has " + tagText(g, e)
                          + " where a pixel data fragment was expected at byte "
                          + std::to_string(p)};
            if (p + 8 + l > end)
                throw Bad{"pixel data fragment at byte " + std::to_string(p) + " claims "
                          + std::to_string(l)
                          + " bytes, past the end of the file (the file is truncated)"};
            if (items++ > 0) h_.pixelBytes += l;
            p += 8 + std::uint64_t(l);
        }
    }

    /// The top-level values the volume needs.
    void take(std::uint16_t g, std::uint16_t e, std::uint64_t value, std::uint64_t len, bool big)
    {
        const std::uint32_t key = std::uint32_t(g) << 16 | e;
        auto text = [&] {
            if (len > 65536)
                throw Bad{"element " + tagText(g, e) + " is " + std::to_string(len)
                          + " bytes long: expected a short value"};
            std::string s(std::size_t(len), '\0');
            if (len && !read(value, &s[0], std::size_t(len)))
                throw Bad{"ends inside element " + tagText(g, e)};
            return s;
        };
        auto us = [&](unsigned& out, bool* has) {
            if (len != 2)
                throw Bad{"element " + tagText(g, e) + " is " + std::to_string(len)
                          + " bytes: expected one US (2 bytes)"};
            unsigned char b[2];
            readAt(value, b, 2);
            out = u16(b, big);
            if (has) *has = true;
        };
        switch (key) {
        case 0x00020002:
            h_.sopClass = trimValue(text());
            break;
        case 0x00020010:
            h_.transferSyntax = trimValue(text());
            break;
        case 0x00080016:
            if (h_.sopClass.empty()) h_.sopClass = trimValue(text());
            break;
        case 0x0020000e:
            h_.seriesUid = trimValue(text());
            break;
        case 0x00200032:
            h_.position = numbers(text(), "ImagePositionPatient");
            break;
        case 0x00200037:
            h_.orientation = numbers(text(), "ImageOrientationPatient");
            break;
        case 0x00280002:
            us(h_.samples, nullptr);
            break;
        case 0x00280004:
            h_.photometric = trimValue(text());
            break;
        case 0x00280008:
            h_.numberOfFrames = trimValue(text());
            break;
        case 0x00280010:
            us(h_.rows, &h_.hasRows);
            break;
        case 0x00280011:
            us(h_.columns, &h_.hasColumns);
            break;
        case 0x00280030:
            h_.pixelSpacing = numbers(text(), "PixelSpacing");
            break;
        case 0x00280100:
            us(h_.bitsAllocated, &h_.hasBitsAllocated);
            break;
        case 0x00280101:
            us(h_.bitsStored, &h_.hasBitsStored);
            break;
        case 0x00280102:
            us(h_.highBit, &h_.hasHighBit);
            break;
        case 0x00280103:
            us(h_.pixelRep, nullptr);
            break;
        case 0x00281052: {
            auto v = numbers(text(), "RescaleIntercept");
            if (v.size() > 1) throw Bad{"RescaleIntercept is not one number"};
            if (!v.empty()) h_.intercept = v[0];
            break;
        }
        case 0x00281053: {
            auto v = numbers(text(), "RescaleSlope");
            if (v.size() > 1) throw Bad{"RescaleSlope is not one number"};
            if (!v.empty()) h_.slope = v[0];
            break;
        }
        case 0x3004000c:
            h_.gridOffsets = numbers(text(), "GridFrameOffsetVector");
            break;
        case 0x3004000e: {
            auto v = numbers(text(), "DoseGridScaling");
            if (v.size() > 1) throw Bad{"DoseGridScaling is not one number"};
            if (!v.empty()) h_.doseScaling = v[0];
            break;
        }
        default:
            break;
        }
    }
};

void checkHeader(Checked& c);

} // namespace

bool looksLikeDicom(const std::string& file)
{
    std::string ext = fs::path(file).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".dcm" || ext == ".dicom") return true;
    std::ifstream in(file, std::ios::binary);
    char head[132];
    in.read(head, 132);
    return in.gcount() == 132 && std::memcmp(head + 128, "DICM", 4) == 0;
}

/// Walks @a file's header and checks that it is a grey-scale image GDCM can be given.
Checked checkFile(const std::string& file)
{
    Checked c;
    std::error_code ec;
    const std::uint64_t size = fs::file_size(file, ec);
    std::ifstream in(file, std::ios::binary);
    if (ec || !in) {
        c.why = "cannot be opened";
        return c;
    }
    try {
        c.h = Walker(in, size).run();
        checkHeader(c);
    } catch (const Bad& b) {
        c.why = b.why;
    }
    return c;
}

namespace {

/// The checks of checkFile on a walked header; throws Bad.
void checkHeader(Checked& c)
{
    const Header& h = c.h;
    if (h.sopClass == "1.2.840.10008.1.3.10") {
        throw Bad{"is a DICOMDIR (an index of the files, not an image)"};
    }
    if (h.floatPixelData) {
        throw Bad{"holds float pixel data (7fe0,0008/0009): not supported"};
    }
    if (!h.pixelData) {
        throw Bad{"holds no pixel data (7fe0,0010): not an image"};
    }
    c.image = true;
    auto bad = [](const std::string& w) { throw Bad{w}; };
    if (!h.hasRows || !h.hasColumns || h.rows == 0 || h.columns == 0)
        bad("has no valid Rows/Columns: expected both, above 0");
    if (h.samples != 1)
        bad("has " + std::to_string(h.samples) + " samples per pixel (" + h.photometric
            + "): expected grey-scale (1)");
    if (!h.hasBitsAllocated
        || !(h.bitsAllocated == 8 || h.bitsAllocated == 16 || h.bitsAllocated == 32))
        bad("has BitsAllocated "
            + (h.hasBitsAllocated ? std::to_string(h.bitsAllocated) : std::string("missing"))
            + ": expected 8, 16 or 32");
    const unsigned stored = h.hasBitsStored ? h.bitsStored : h.bitsAllocated;
    if (stored == 0 || stored > h.bitsAllocated)
        bad("has BitsStored " + std::to_string(stored) + ": expected 1 to BitsAllocated ("
            + std::to_string(h.bitsAllocated) + ")");
    if (h.hasHighBit && (h.highBit + 1 < stored || h.highBit >= h.bitsAllocated))
        bad("has HighBit " + std::to_string(h.highBit)
            + ": expected BitsStored - 1 to BitsAllocated - 1");
    if (h.pixelRep > 1)
        bad("has PixelRepresentation " + std::to_string(h.pixelRep) + ": expected 0 or 1");
    if (!h.photometric.empty() && h.photometric != "MONOCHROME1" && h.photometric != "MONOCHROME2")
        bad("has PhotometricInterpretation " + h.photometric
            + ": expected MONOCHROME1 or MONOCHROME2");
    if (h.numberOfFrames) {
        const std::vector<double> f = numbers(*h.numberOfFrames, "NumberOfFrames");
        if (f.size() != 1 || f[0] < 1 || f[0] != std::floor(f[0]) || f[0] > 1e6)
            bad("has NumberOfFrames '" + *h.numberOfFrames + "': expected a whole number from 1");
        c.frames = std::uint64_t(f[0]);
    }
    if (!h.gridOffsets.empty() && h.gridOffsets.size() != c.frames)
        bad("has " + std::to_string(h.gridOffsets.size()) + " GridFrameOffsetVector values for "
            + std::to_string(c.frames) + " frame" + (c.frames == 1 ? "" : "s")
            + (h.numberOfFrames ? "" : " (no NumberOfFrames)") + ": expected one per frame");
    const std::uint64_t need = std::uint64_t(h.rows) * h.columns * c.frames * (h.bitsAllocated / 8);
    std::ostringstream dims;
    dims << h.columns << " x " << h.rows
         << (c.frames > 1 ? " x " + std::to_string(c.frames) : std::string()) << " "
         << h.bitsAllocated << "-bit pixels";
    if (!h.encapsulated) {
        const gdcm::TransferSyntax ts = gdcm::TransferSyntax::GetTSType(h.transferSyntax.c_str());
        if (ts.IsEncapsulated())
            bad("has transfer syntax " + h.transferSyntax
                + " but native (not encapsulated) pixel data");
        if (h.pixelBytes < need)
            bad("holds " + std::to_string(h.pixelBytes) + " bytes of pixel data: " + dims.str()
                + " need " + std::to_string(need)
                + " (the pixel data is truncated or the header is wrong)");
    } else if (need > kDecodeSlack + kDecodeRatio * h.pixelBytes) {
        bad("holds " + std::to_string(h.pixelBytes) + " bytes of compressed pixel data for "
            + dims.str() + " (" + std::to_string(need) + " bytes): more than "
            + std::to_string(kDecodeRatio) + " to 1, the header is wrong or the data is truncated");
    }
}
} // namespace

} // namespace dicom
} // namespace detail
} // namespace splinevdb
