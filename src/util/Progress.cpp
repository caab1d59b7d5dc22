// Console progress and clean cancellation.
#include <splinevdb/util/Progress.h>

#include <csignal>
#include <cstdio>

#include <unistd.h>

namespace splinevdb {

namespace {
volatile std::sig_atomic_t gInterrupted = 0;
extern "C" void onInterruptSignal(int) { gInterrupted = 1; }
} // namespace

ConsoleProgress::ConsoleProgress(bool enabled) : mEnabled(enabled) {}

bool ConsoleProgress::stderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

void ConsoleProgress::installInterruptHandler()
{
    struct sigaction sa {};
    sa.sa_handler = onInterruptSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
}

bool ConsoleProgress::interruptRequested() { return gInterrupted != 0; }

void ConsoleProgress::start(const char* name)
{
    std::lock_guard<std::mutex> lock(mMutex);
    mName = name ? name : "working";
    mLast = -1;
    if (mEnabled) {
        std::fprintf(stderr, "\r\033[Ksplinevdb: %s", mName.c_str());
        std::fflush(stderr);
    }
}

void ConsoleProgress::end()
{
    std::lock_guard<std::mutex> lock(mMutex);
    if (mEnabled) {
        std::fprintf(stderr, "\r\033[K");
        std::fflush(stderr);
    }
    mName.clear();
}

bool ConsoleProgress::wasInterrupted(int percent)
{
    if (mEnabled && percent >= 0 && percent <= 100 && percent > mLast.load()) {
        std::lock_guard<std::mutex> lock(mMutex);
        if (percent > mLast.load()) { // monotonic, although parallel tasks report out of order
            mLast = percent;
            std::fprintf(stderr, "\r\033[Ksplinevdb: %s %3d%%", mName.c_str(), percent);
            std::fflush(stderr);
        }
    }
    return interruptRequested();
}

} // namespace splinevdb
