// NumPy .npz archives: a zip of .npy members, stored or deflated (zlib).
#include "ArrayDecode.h"

#include <splinevdb/read/NpyReader.h>
#include <splinevdb/util/Error.h>

#include <zlib.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <vector>

namespace splinevdb {

namespace {

struct Member {
    std::string name;
    std::uint16_t method = 0;
    std::uint64_t packedSize = 0, size = 0, localOffset = 0;
};

std::uint64_t le(const unsigned char* p, int n)
{
    std::uint64_t v = 0;
    for (int b = n - 1; b >= 0; --b) v = (v << 8) | p[b];
    return v;
}

std::vector<unsigned char> readAt(std::ifstream& in, const std::string& path, std::uint64_t offset,
                                  std::uint64_t n)
{
    std::vector<unsigned char> b(static_cast<std::size_t>(n));
    in.clear();
    in.seekg(std::streamoff(offset));
    in.read(reinterpret_cast<char*>(b.data()), std::streamsize(n));
    if (std::uint64_t(in.gcount()) != n)
        throw Error(path, "truncated .npz archive: expected " + std::to_string(n)
                              + " bytes at offset " + std::to_string(offset));
    return b;
}

std::vector<Member> directory(std::ifstream& in, const std::string& path)
{
    const std::uint64_t size = detail::fileSize(path);
    const std::uint64_t tail = std::min<std::uint64_t>(size, 65557);
    const std::vector<unsigned char> t = readAt(in, path, size - tail, tail);
    std::ptrdiff_t eocd = -1;
    for (std::ptrdiff_t n = std::ptrdiff_t(tail) - 22; n >= 0; --n)
        if (le(&t[std::size_t(n)], 4) == 0x06054b50) {
            eocd = n;
            break;
        }
    if (eocd < 0)
        throw Error(path, "not a zip archive (no end-of-central-directory record): expected a .npz "
                          "file from np.savez");
    const unsigned char* e = &t[std::size_t(eocd)];
    std::uint64_t entries = le(e + 10, 2), cdSize = le(e + 12, 4), cdOffset = le(e + 16, 4);
    if (cdOffset == 0xffffffffu || entries == 0xffff) { // zip64
        const std::uint64_t locPos = size - tail + std::uint64_t(eocd) - 20;
        const auto loc = readAt(in, path, locPos, 20);
        if (le(loc.data(), 4) != 0x07064b50)
            throw Error(path, "corrupt zip64 archive: no zip64 locator");
        const auto z = readAt(in, path, le(loc.data() + 8, 8), 56);
        if (le(z.data(), 4) != 0x06064b50)
            throw Error(path, "corrupt zip64 archive: no zip64 end record");
        entries = le(z.data() + 32, 8), cdSize = le(z.data() + 40, 8),
        cdOffset = le(z.data() + 48, 8);
    }
    if (cdOffset + cdSize > size)
        throw Error(path,
                    "corrupt .npz archive: the central directory lies beyond the end of the file");
    const auto cd = readAt(in, path, cdOffset, cdSize);
    std::vector<Member> out;
    std::size_t p = 0;
    for (std::uint64_t n = 0; n < entries; ++n) {
        if (p + 46 > cd.size() || le(&cd[p], 4) != 0x02014b50)
            throw Error(path, "corrupt .npz central directory");
        Member m;
        m.method = std::uint16_t(le(&cd[p + 10], 2));
        m.packedSize = le(&cd[p + 20], 4);
        m.size = le(&cd[p + 24], 4);
        const std::size_t nameLen = std::size_t(le(&cd[p + 28], 2)),
                          extraLen = std::size_t(le(&cd[p + 30], 2)),
                          commentLen = std::size_t(le(&cd[p + 32], 2));
        m.localOffset = le(&cd[p + 42], 4);
        if (p + 46 + nameLen + extraLen > cd.size())
            throw Error(path, "corrupt .npz central directory");
        m.name.assign(reinterpret_cast<const char*>(&cd[p + 46]), nameLen);
        // zip64 extra field: the 0xffffffff values follow in order size, packed size, offset
        for (std::size_t x = p + 46 + nameLen; x + 4 <= p + 46 + nameLen + extraLen;) {
            const std::uint64_t id = le(&cd[x], 2), len = le(&cd[x + 2], 2);
            if (id == 1) {
                std::size_t f = x + 4;
                if (m.size == 0xffffffffu && f + 8 <= x + 4 + len) m.size = le(&cd[f], 8), f += 8;
                if (m.packedSize == 0xffffffffu && f + 8 <= x + 4 + len)
                    m.packedSize = le(&cd[f], 8), f += 8;
                if (m.localOffset == 0xffffffffu && f + 8 <= x + 4 + len)
                    m.localOffset = le(&cd[f], 8), f += 8;
            }
            x += 4 + std::size_t(len);
        }
        out.push_back(m);
        p += 46 + nameLen + extraLen + commentLen;
    }
    return out;
}

std::string arrayName(const std::string& member)
{
    return member.size() > 4 && member.compare(member.size() - 4, 4, ".npy") == 0
               ? member.substr(0, member.size() - 4)
               : member;
}

} // namespace

std::vector<std::string> listNpz(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    std::vector<std::string> names;
    for (const Member& m : directory(in, path)) names.push_back(arrayName(m.name));
    return names;
}

/// The member @a array names (or the only one).
const Member& pickMember(const std::string& path, const std::vector<Member>& members,
                         const std::string& array)
{
    std::string names;
    for (const Member& m : members) names += (names.empty() ? "" : ", ") + arrayName(m.name);
    if (array.empty()) {
        if (members.size() != 1)
            throw Error(path, "holds " + std::to_string(members.size()) + " arrays (" + names
                                  + "): expected --array NAME to pick one");
        return members[0];
    }
    const Member* pick = nullptr;
    for (const Member& m : members)
        if (arrayName(m.name) == array || m.name == array) pick = &m;
    if (!pick) throw Error(path, "has no array '" + array + "': expected one of " + names);
    return *pick;
}

/// Copies (stored) or inflates (deflate) @a packed bytes of @a in from @a dataOffset into @a out;
/// returns the bytes written.
std::uint64_t extractMember(std::ifstream& in, const std::string& label, const Member& m,
                            std::uint64_t dataOffset, std::FILE* out)
{
    in.clear();
    in.seekg(std::streamoff(dataOffset));
    std::vector<char> buf(1 << 20), obuf(1 << 20);
    std::uint64_t left = m.packedSize, written = 0;
    z_stream zs{};
    if (m.method == 8 && inflateInit2(&zs, -15) != Z_OK) throw Error(label, "cannot start zlib");
    struct End {
        z_stream* z;
        bool on;
        ~End()
        {
            if (on) inflateEnd(z);
        }
    } end{&zs, m.method == 8};
    int rc = Z_OK;
    while (left > 0) {
        const std::size_t n = std::size_t(std::min<std::uint64_t>(left, buf.size()));
        in.read(buf.data(), std::streamsize(n));
        if (std::size_t(in.gcount()) != n)
            throw Error(label, "read failed: the archive ended early");
        left -= n;
        if (m.method == 0) {
            if (std::fwrite(buf.data(), 1, n, out) != n)
                throw Error(label, "cannot write a temporary file");
            written += n;
            continue;
        }
        zs.next_in = reinterpret_cast<Bytef*>(buf.data());
        zs.avail_in = uInt(n);
        do {
            zs.next_out = reinterpret_cast<Bytef*>(obuf.data());
            zs.avail_out = uInt(obuf.size());
            rc = inflate(&zs, Z_NO_FLUSH);
            if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR)
                throw Error(label, std::string("corrupt deflate data (zlib: ")
                                       + (zs.msg ? zs.msg : "error") + ")");
            const std::size_t got = obuf.size() - zs.avail_out;
            if (std::fwrite(obuf.data(), 1, got, out) != got)
                throw Error(label, "cannot write a temporary file");
            written += got;
        } while (zs.avail_out == 0 && rc != Z_STREAM_END);
        if (rc == Z_STREAM_END) break;
    }
    return written;
}

DenseVolume readNpz(const std::string& path, const std::string& array, const NpyOptions& opt,
                    openvdb::util::NullInterrupter* interrupter)
{
    detail::fileSize(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    const std::vector<Member> members = directory(in, path);
    const Member& pick = pickMember(path, members, array);
    const std::string label = path + "[" + arrayName(pick.name) + "]";
    if (pick.method != 0 && pick.method != 8)
        throw Error(
            label,
            "zip compression method " + std::to_string(pick.method)
                + " is not supported: expected stored (np.savez) or deflate (np.savez_compressed)");
    const auto lh = readAt(in, path, pick.localOffset, 30);
    if (le(lh.data(), 4) != 0x04034b50)
        throw Error(label, "corrupt .npz archive: bad local header");
    const std::uint64_t dataOffset =
        pick.localOffset + 30 + le(lh.data() + 26, 2) + le(lh.data() + 28, 2);
    if (dataOffset + pick.packedSize > detail::fileSize(path))
        throw Error(label, "truncated .npz archive: the member ends beyond the end of the file");

    // Extract the member to a private temporary file and read it as a .npy.
    std::string tmp = (std::filesystem::temp_directory_path() / "splinevdb-npz-XXXXXX").string();
    const int fd = ::mkstemp(&tmp[0]);
    if (fd < 0)
        throw Error(label, std::string("cannot create a temporary file: ") + std::strerror(errno));
    struct Remove {
        std::string p;
        int fd;
        ~Remove()
        {
            ::close(fd);
            std::remove(p.c_str());
        }
    } cleanup{tmp, fd};
    std::FILE* out = ::fdopen(::dup(fd), "wb");
    if (!out) throw Error(label, "cannot write a temporary file");
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> outGuard(out, &std::fclose);
    const std::uint64_t written = extractMember(in, label, pick, dataOffset, out);
    outGuard.reset();
    if (written != pick.size)
        throw Error(label, "member holds " + std::to_string(written) + " bytes, expected "
                               + std::to_string(pick.size)
                               + ": the archive is truncated or corrupt");
    DenseVolume vol;
    try {
        vol = readNpy(tmp, opt, interrupter);
    } catch (const Error& e) {
        std::string msg = e.what();
        if (msg.rfind(tmp, 0) == 0) msg = msg.substr(tmp.size() + 2);
        throw Error(label, msg);
    }
    vol.sourceFile = path;
    vol.sourceFormat = "npz";
    return vol;
}

} // namespace splinevdb
