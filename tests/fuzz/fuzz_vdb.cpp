// libFuzzer target: the .vdb loading path of `info` and `render` (readVdbFile, summarizeFile,
// selectFloatGrid).
#include "FuzzSupport.h"
#include <splinevdb/io/VdbFile.h>
#include <splinevdb/pipeline/GridInfo.h>
#include <cstdlib>
#include <exception>
#include <new>

// OpenVDB sizes some buffers by lengths read from the file (io::bloscFromStream allocates the
// compressed size a leaf claims). The release build's operator new throws std::bad_alloc for a
// request the machine cannot satisfy, and splinevdb reports that as a one-line error; ASan's
// operator new aborts instead. This target therefore routes operator new through malloc (which
// ASan still checks for overflows, use-after-free and leaks) and throws std::bad_alloc above
// 4 GiB, more than any input of at most 64 KiB may legitimately need. Touched memory stays
// bounded by libFuzzer's -rss_limit_mb.
namespace {
constexpr std::size_t kCap = std::size_t(4) << 30;
void* allocate(std::size_t n, std::size_t align)
{
    if (n > kCap) throw std::bad_alloc();
    void* p = nullptr;
    if (align <= alignof(std::max_align_t))
        p = std::malloc(n ? n : 1);
    else if (posix_memalign(&p, align, n ? n : 1) != 0)
        p = nullptr;
    if (!p) throw std::bad_alloc();
    return p;
}
} // namespace
void* operator new(std::size_t n) { return allocate(n, 0); }
void* operator new[](std::size_t n) { return allocate(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return allocate(n, std::size_t(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return allocate(n, std::size_t(a)); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept
{
    try {
        return allocate(n, 0);
    } catch (...) {
        return nullptr;
    }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept
{
    try {
        return allocate(n, 0);
    } catch (...) {
        return nullptr;
    }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    splinevdb::initialize();
    const std::string path = fuzzsupport::writeTemp(data, size, ".vdb");
    try {
        const auto s = splinevdb::summarizeFile(path);
        (void)splinevdb::formatSummary(s);
    } catch (const std::exception&) {}
    try {
        auto contents = splinevdb::readVdbFile(path);
        (void)splinevdb::selectFloatGrid(contents.grids, "", path);
    } catch (const std::exception&) {}
    return 0;
}
