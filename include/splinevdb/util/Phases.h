/// @file Phases.h
/// @brief Wall-clock phase times of a run (read, coefficients, rays, write, ...), for `--stats`.
///
/// A PhaseClock hands out laps: each lap() books the time since the previous one under a name,
/// so consecutive phases add up to the time since the clock started, with nothing left out.
/// processSeconds() gives the time since the process started, so that a tool can also report
/// what happened before main() (loading shared libraries).
///
/// @code
/// splinevdb::PhaseClock clock;
/// auto grids = splinevdb::readGrids(path);
/// clock.lap("read");
/// auto image = splinevdb::renderGrids(grids, opt, path);
/// clock.lap("render");
/// std::cerr << clock.times().table();
/// @endcode
#pragma once

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {

/// @brief Named wall-clock durations in seconds, in the order they happened.
struct PhaseTimes {
    std::vector<std::pair<std::string, double>> list; ///< (phase, seconds)
    /// @brief Appends @a seconds to phase @a name (a new entry, or added to the last one of that
    /// name).
    void add(const std::string& name, double seconds);
    /// @brief Appends every phase of @a other, each name prefixed by @a prefix.
    void append(const PhaseTimes& other, const std::string& prefix = "");
    /// @brief Sum of all phases.
    double total() const;
    /// @brief One line per phase ("  read          0.123 s  12.3%") and a closing "total" line.
    std::string table() const;
};

/// @brief Books laps into a PhaseTimes (steady clock).
class PhaseClock
{
public:
    PhaseClock() : mLast(std::chrono::steady_clock::now()) {}
    /// @brief Books the time since the previous lap (or construction) under @a name; returns it.
    double lap(const std::string& name);
    /// @brief Seconds since the previous lap, without booking them.
    double sinceLap() const;
    /// @brief Books @a seconds under @a name (time measured inside a call); the lap mark stays.
    void book(const std::string& name, double seconds) { mTimes.add(name, seconds); }
    const PhaseTimes& times() const { return mTimes; }
    PhaseTimes& times() { return mTimes; }

private:
    std::chrono::steady_clock::time_point mLast;
    PhaseTimes mTimes;
};

/// @brief Seconds since this process started (from /proc/self/stat, 10 ms resolution), or a
/// negative value when that is not known.
double processSeconds();

} // namespace splinevdb
