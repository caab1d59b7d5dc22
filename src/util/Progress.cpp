// Console progress and clean cancellation.
#include <splinevdb/util/Progress.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <unistd.h>

namespace splinevdb {

namespace {
volatile std::sig_atomic_t gInterrupted = 0;
extern "C" void onInterruptSignal(int sig) { gInterrupted = sig; }
} // namespace

ConsoleProgress::ConsoleProgress(bool enabled) : mEnabled(enabled) {}

bool ConsoleProgress::stderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

void ConsoleProgress::installInterruptHandler()
{
    struct sigaction sa {};
    sa.sa_handler = onInterruptSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        struct sigaction old {};
        // A signal ignored by whoever started us (nohup, a shell's background job) stays ignored.
        if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
        ::sigaction(sig, &sa, nullptr);
    }
}

bool ConsoleProgress::interruptRequested() { return gInterrupted != 0; }

int ConsoleProgress::interruptSignal() { return int(gInterrupted); }

void ConsoleProgress::pauseForTest(const char* phase)
{
    const char* want = std::getenv("SPLINEVDB_TEST_PAUSE");
    if (!want || !phase || std::strcmp(want, phase) != 0) return;
    std::fprintf(stderr, "splinevdb: paused at %s\n", phase);
    std::fflush(stderr);
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!interruptRequested() && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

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
