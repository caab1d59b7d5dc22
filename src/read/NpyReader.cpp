// NumPy .npy files: header parsing (a small Python-literal parser) and array decoding.
#include <splinevdb/read/NpyReader.h>
#include <splinevdb/read/RawReader.h>
#include <splinevdb/util/Error.h>

#include "ArrayDecode.h"

#include <cctype>
#include <cstring>
#include <fstream>
#include <limits>
#include <utility>

namespace splinevdb {

namespace {

/// A value of the Python literal subset used by .npy headers.
struct PyValue {
    enum Kind { None, Bool, Int, Str, Tuple, List, Dict } kind = None;
    bool b = false;
    std::uint64_t i = 0;
    std::string s;
    std::vector<PyValue> items;
    std::vector<std::pair<std::string, PyValue>> dict;
};

class LiteralParser
{
public:
    LiteralParser(const std::string& text, const std::string& path) : mText(text), mPath(path) {}

    PyValue parseTop()
    {
        PyValue v = parse();
        skipSpace();
        if (mPos != mText.size()) fail("unexpected text after the header dictionary");
        return v;
    }

private:
    [[noreturn]] void fail(const std::string& what) const
    {
        throw Error(mPath, "malformed .npy header (" + what + " at character "
                               + std::to_string(mPos)
                               + "): expected a dictionary like {'descr': '<f4', 'fortran_order': "
                                 "False, 'shape': (nz, ny, nx)}");
    }
    void skipSpace()
    {
        while (mPos < mText.size() && std::isspace(static_cast<unsigned char>(mText[mPos]))) ++mPos;
    }
    bool accept(char c)
    {
        skipSpace();
        if (mPos < mText.size() && mText[mPos] == c) {
            ++mPos;
            return true;
        }
        return false;
    }
    PyValue parse()
    {
        skipSpace();
        if (mPos >= mText.size()) fail("unexpected end");
        const char c = mText[mPos];
        PyValue v;
        if (c == '{') {
            ++mPos;
            v.kind = PyValue::Dict;
            while (!accept('}')) {
                PyValue key = parse();
                if (key.kind != PyValue::Str) fail("dictionary key is not a string");
                if (!accept(':')) fail("missing ':'");
                v.dict.emplace_back(key.s, parse());
                if (!accept(',')) {
                    if (!accept('}')) fail("missing ',' or '}'");
                    break;
                }
            }
        } else if (c == '(' || c == '[') {
            const char close = c == '(' ? ')' : ']';
            ++mPos;
            v.kind = c == '(' ? PyValue::Tuple : PyValue::List;
            while (!accept(close)) {
                v.items.push_back(parse());
                if (!accept(',')) {
                    if (!accept(close)) fail(std::string("missing ',' or '") + close + "'");
                    break;
                }
            }
        } else if (c == '\'' || c == '"') {
            ++mPos;
            v.kind = PyValue::Str;
            while (mPos < mText.size() && mText[mPos] != c) {
                if (mText[mPos] == '\\' && mPos + 1 < mText.size()) ++mPos;
                v.s += mText[mPos++];
            }
            if (mPos >= mText.size()) fail("unterminated string");
            ++mPos;
        } else if (std::isdigit(static_cast<unsigned char>(c))) {
            v.kind = PyValue::Int;
            while (mPos < mText.size() && std::isdigit(static_cast<unsigned char>(mText[mPos]))) {
                const std::uint64_t d = std::uint64_t(mText[mPos] - '0');
                if (v.i > (std::numeric_limits<std::uint64_t>::max() - d) / 10)
                    fail("integer too large");
                v.i = v.i * 10 + d;
                ++mPos;
            }
            if (mPos < mText.size() && (mText[mPos] == 'L' || mText[mPos] == 'l'))
                ++mPos; // Python 2 long
        } else if (c == '-') {
            fail("negative number");
        } else {
            std::size_t end = mPos;
            while (end < mText.size() && std::isalpha(static_cast<unsigned char>(mText[end])))
                ++end;
            const std::string word = mText.substr(mPos, end - mPos);
            if (word == "True" || word == "False") {
                v.kind = PyValue::Bool;
                v.b = word == "True";
            } else if (word == "None") {
                v.kind = PyValue::None;
            } else {
                fail("unexpected '" + std::string(1, c) + "'");
            }
            mPos = end;
        }
        return v;
    }

    const std::string& mText;
    const std::string& mPath;
    std::size_t mPos = 0;
};

std::string shapeText(const std::vector<std::uint64_t>& s)
{
    std::string t = "(";
    for (std::size_t n = 0; n < s.size(); ++n) t += (n ? ", " : "") + std::to_string(s[n]);
    if (s.size() == 1) t += ",";
    return t + ")";
}

void parseDescr(const std::string& path, const std::string& descr, NpyHeader& h)
{
    const auto reject = [&](const std::string& why) {
        throw Error(
            path, "dtype '" + descr + "' " + why
                      + "; supported: uint8, int8, uint16, int16, uint32, int32, float32, float64");
    };
    std::size_t p = 0;
    char order = '=';
    if (!descr.empty() && std::strchr("<>|=", descr[0])) order = descr[p++];
    if (p >= descr.size()) reject("is not a numeric type");
    const char kind = descr[p++];
    const std::string digits = descr.substr(p);
    if (digits.empty() || digits.size() > 2
        || digits.find_first_not_of("0123456789") != std::string::npos)
        reject("is not a simple numeric type");
    const int size = std::stoi(digits);
    switch (kind) {
    case 'b':
        reject("(boolean) is not supported: convert it first, e.g. a.astype(np.uint8)");
        break;
    case 'u':
    case 'i':
        if (size == 1)
            h.type = kind == 'u' ? ScalarType::U8 : ScalarType::I8;
        else if (size == 2)
            h.type = kind == 'u' ? ScalarType::U16 : ScalarType::I16;
        else if (size == 4)
            h.type = kind == 'u' ? ScalarType::U32 : ScalarType::I32;
        else if (size == 8)
            reject("(64-bit integer) is not supported: convert it first, e.g. a.astype(np.int32) "
                   "or a.astype(np.float32)");
        else
            reject("has an unusual integer size");
        break;
    case 'f':
        if (size == 4)
            h.type = ScalarType::F32;
        else if (size == 8)
            h.type = ScalarType::F64;
        else if (size == 2)
            reject("(float16) is not supported: convert it first, e.g. a.astype(np.float32)");
        else
            reject("(extended precision) is not supported: convert it first, e.g. "
                   "a.astype(np.float64)");
        break;
    case 'c':
        reject("(complex) is not supported: store the real part or magnitude, e.g. np.abs(a)");
        break;
    default:
        reject("is not a numeric type");
    }
    // '>' big-endian; '<', '|' (single byte) and '=' (native: x86-64 and ARM) little-endian
    if (order == '>')
        h.endian = Endian::Big;
    else
        h.endian = Endian::Little;
}

} // namespace

NpyHeader readNpyHeader(const std::string& path)
{
    const std::uint64_t fileSize = detail::fileSize(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    unsigned char pre[12] = {0};
    in.read(reinterpret_cast<char*>(pre), 10);
    if (in.gcount() < 10 || std::memcmp(pre, "\x93NUMPY", 6) != 0)
        throw Error(path, "not a .npy file (no \\x93NUMPY magic at the start): expected a file "
                          "written by numpy.save");
    NpyHeader h;
    h.major = pre[6];
    h.minor = pre[7];
    std::uint64_t headerLen = 0, prefix = 0;
    if (h.major == 1) {
        headerLen = std::uint64_t(pre[8]) | std::uint64_t(pre[9]) << 8;
        prefix = 10;
    } else if (h.major == 2 || h.major == 3) {
        in.read(reinterpret_cast<char*>(pre + 10), 2);
        if (in.gcount() < 2)
            throw Error(path, "truncated .npy header: the file ends inside the header length");
        headerLen = std::uint64_t(pre[8]) | std::uint64_t(pre[9]) << 8
                    | std::uint64_t(pre[10]) << 16 | std::uint64_t(pre[11]) << 24;
        prefix = 12;
    } else {
        throw Error(path, "unsupported .npy format version " + std::to_string(h.major) + "."
                              + std::to_string(h.minor) + ": expected 1.0, 2.0 or 3.0");
    }
    if (prefix + headerLen > fileSize)
        throw Error(path, "truncated .npy header: expected " + std::to_string(prefix + headerLen)
                              + " bytes of header, found a " + std::to_string(fileSize)
                              + "-byte file");
    std::string text(std::size_t(headerLen), '\0');
    in.read(&text[0], std::streamsize(headerLen));
    if (std::uint64_t(in.gcount()) != headerLen) throw Error(path, "cannot read the .npy header");
    h.dataOffset = prefix + headerLen;

    const PyValue dict = LiteralParser(text, path).parseTop();
    if (dict.kind != PyValue::Dict)
        throw Error(path, "malformed .npy header: expected a dictionary");
    const PyValue* descr = nullptr;
    const PyValue* fortran = nullptr;
    const PyValue* shape = nullptr;
    for (const auto& kv : dict.dict) {
        if (kv.first == "descr")
            descr = &kv.second;
        else if (kv.first == "fortran_order")
            fortran = &kv.second;
        else if (kv.first == "shape")
            shape = &kv.second;
    }
    if (!descr || !fortran || !shape)
        throw Error(
            path, "malformed .npy header: expected the keys 'descr', 'fortran_order' and 'shape'");
    if (descr->kind == PyValue::List)
        throw Error(
            path,
            "structured dtype (record array with named fields): expected a plain numeric array; "
            "save a single field, e.g. np.save(f, a['name'])");
    if (descr->kind != PyValue::Str)
        throw Error(path, "malformed .npy header: 'descr' is not a string");
    h.descr = descr->s;
    parseDescr(path, h.descr, h);
    if (fortran->kind != PyValue::Bool)
        throw Error(path, "malformed .npy header: 'fortran_order' is not True or False");
    h.fortranOrder = fortran->b;
    if (shape->kind != PyValue::Tuple)
        throw Error(path, "malformed .npy header: 'shape' is not a tuple");
    for (const auto& d : shape->items) {
        if (d.kind != PyValue::Int)
            throw Error(path, "malformed .npy header: 'shape' holds a non-integer");
        h.shape.push_back(d.i);
    }
    return h;
}

DenseVolume readNpy(const std::string& path, const NpyOptions& opt,
                    openvdb::util::NullInterrupter* interrupter)
{
    const NpyHeader h = readNpyHeader(path);
    const bool zyx = opt.axes == Axes::ZYX;
    const std::string expected = zyx ? "expected a 3-D array of shape (nz, ny, nx)"
                                     : "expected a 3-D array of shape (nx, ny, nz)";
    std::vector<std::uint64_t> s = h.shape;
    if (s.empty()) throw Error(path, "0-dimensional (scalar) array: " + expected);
    if (s.size() == 1) throw Error(path, "1-D array of shape " + shapeText(s) + ": " + expected);
    if (s.size() > 3) {
        // With zyx the last three axes are z, y, x, so the extra ones lead; with xyz they trail.
        std::string extra;
        const std::size_t nExtra = s.size() - 3;
        for (std::size_t n = 0; n < nExtra; ++n) {
            const std::size_t axis = zyx ? n : 3 + n;
            extra += (n ? ", " : "") + std::string("axis ") + std::to_string(axis) + " of size "
                     + std::to_string(s[axis]);
        }
        const std::string hint = zyx ? "save a single volume, e.g. np.save(f, a[0])"
                                     : "save a single volume, e.g. np.save(f, a[..., 0])";
        throw Error(path, std::to_string(s.size()) + "-D array of shape " + shapeText(s) + ": "
                              + expected + "; the extra dimension"
                              + (nExtra > 1 ? "s are " : " is ") + extra + "; " + hint);
    }
    if (s.size() == 2) { // a single slice: nz = 1
        if (zyx)
            s.insert(s.begin(), 1);
        else
            s.push_back(1);
    }
    for (std::uint64_t d : h.shape)
        if (d == 0)
            throw Error(path, "empty array of shape " + shapeText(h.shape)
                                  + ": expected at least one element");
    const std::array<std::uint64_t, 3> dims =
        zyx ? std::array<std::uint64_t, 3>{{s[2], s[1], s[0]}}
            : std::array<std::uint64_t, 3>{{s[0], s[1], s[2]}};
    const std::size_t esize = scalarTypeSize(h.type);
    const std::uint64_t count = checkedSampleCount(path, dims, esize);
    const std::uint64_t bytes = count * esize;
    const std::uint64_t size = detail::fileSize(path);
    if (size - h.dataOffset < bytes)
        throw Error(path, "truncated .npy file: expected " + std::to_string(bytes) + " bytes of "
                              + h.descr + " data for shape " + shapeText(h.shape) + " after the "
                              + std::to_string(h.dataOffset) + "-byte header, found "
                              + std::to_string(size - h.dataOffset));
    // C order: last index fastest. zyx + C and xyz + Fortran are x fastest; the other two are z
    // fastest.
    const bool zFastest = zyx == h.fortranOrder;
    DenseVolume vol;
    vol.values =
        detail::decodeArray(path, h.dataOffset, h.type, h.endian, dims, zFastest, interrupter);
    vol.dims = {{std::size_t(dims[0]), std::size_t(dims[1]), std::size_t(dims[2])}};
    vol.sourceFile = path;
    vol.sourceFormat = "npy";
    vol.sourceType = scalarTypeName(h.type);
    return vol;
}

} // namespace splinevdb
