// ImageWriter.h: image files through the OpenImageIO plugin (src/plugin/ImagePlugin.h).
#include <splinevdb/write/ImageWriter.h>

#include "../plugin/ImagePlugin.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <mutex>
#include <thread>

namespace splinevdb {

namespace fs = std::filesystem;

std::string imageExtension(const std::string& path)
{
    const std::string name = fs::path(path).filename().string();
    const auto dot = name.find_last_of('.');
    if (dot == std::string::npos) return "";
    std::string ext = name.substr(dot + 1);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

void writeImage(const std::string& path, const RenderImage& img, const ImageWriteOptions& opt)
{
    detail::imagePlugin().writeImage(path, img, opt);
}

ImageChannels readImageChannels(const std::string& path)
{
    return detail::imagePlugin().readImageChannels(path);
}

RenderImage readImageRGBA(const std::string& path)
{
    return detail::imagePlugin().readImageRGBA(path);
}

void loadImageIO() { detail::imagePlugin(); }

void preloadImageIO()
{
    // Joined at exit, so that no thread is still inside dlopen while the process ends (a detached
    // one could be there when LeakSanitizer's exit-time check runs, which crashes it).
    struct Loader {
        std::thread thread;
        ~Loader()
        {
            if (thread.joinable()) thread.join();
        }
    };
    static Loader loader;
    static std::once_flag once;
    std::call_once(once, [] {
        // TBB loads its helper libraries (tbbmalloc, tbbbind) with dlopen when its scheduler first
        // runs, and dlopen holds the loader's lock for the whole of OpenImageIO's load (about 0.3 s
        // of relocations in Debian's build): the first parallel loop would wait for it. Start the
        // scheduler and its workers first.
        tbb::parallel_for(0, 64, [](int) { std::this_thread::yield(); });
        // Errors are left for the first real use to report.
        loader.thread = std::thread([] {
            try {
                detail::imagePlugin();
            } catch (...) {}
        });
    });
}

} // namespace splinevdb
