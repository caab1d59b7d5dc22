// Phase times: laps of a steady clock, and the process's age from /proc.
#include <splinevdb/util/Phases.h>

#include <cstdio>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unistd.h>

namespace splinevdb {

void PhaseTimes::add(const std::string& name, double seconds)
{
    if (!list.empty() && list.back().first == name)
        list.back().second += seconds;
    else
        list.emplace_back(name, seconds);
}

void PhaseTimes::append(const PhaseTimes& other, const std::string& prefix)
{
    for (const auto& p : other.list) add(prefix + p.first, p.second);
}

double PhaseTimes::total() const
{
    double t = 0.0;
    for (const auto& p : list) t += p.second;
    return t;
}

std::string PhaseTimes::table() const
{
    std::ostringstream s;
    const double t = total();
    s << std::fixed;
    for (const auto& p : list)
        s << "  " << std::left << std::setw(22) << p.first << std::right << std::setprecision(3)
          << std::setw(8) << p.second << " s " << std::setprecision(1) << std::setw(6)
          << (t > 0 ? 100.0 * p.second / t : 0.0) << "%\n";
    s << "  " << std::left << std::setw(22) << "total" << std::right << std::setprecision(3)
      << std::setw(8) << t << " s\n";
    return s.str();
}

double PhaseClock::lap(const std::string& name)
{
    const auto now = std::chrono::steady_clock::now();
    const double d = std::chrono::duration<double>(now - mLast).count();
    mLast = now;
    mTimes.add(name, d);
    return d;
}

double PhaseClock::sinceLap() const
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - mLast).count();
}

double processSeconds()
{
    // Field 22 of /proc/self/stat: start time in clock ticks after boot; CLOCK_BOOTTIME is the same
    // clock.
    std::ifstream in("/proc/self/stat");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t close = text.rfind(')'); // the command name may hold spaces
    if (close == std::string::npos) return -1.0;
    std::istringstream fields(text.substr(close + 2));
    std::string f;
    unsigned long long start = 0;
    for (int i = 3; i <= 22 && fields >> f; ++i)
        if (i == 22) start = std::stoull(f);
    const long hz = ::sysconf(_SC_CLK_TCK);
    timespec ts{};
    if (start == 0 || hz <= 0 || ::clock_gettime(CLOCK_BOOTTIME, &ts) != 0) return -1.0;
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec) - double(start) / double(hz);
}

} // namespace splinevdb
