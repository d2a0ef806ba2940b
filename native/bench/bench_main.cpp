// mend_bench CASE POINTS [HOLES]: runs one benchmark case on a procedural cloud and prints one
// JSON line with per-stage wall times (s) and the process's peak resident memory (MiB).
// bench/run.py runs each case in its own process and prints the table.
#include "bench_cases.h"

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace mend::bench {

double peakMemoryMiB() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return usage.ru_maxrss / 1024.0;  // Linux reports KiB
}

void StageTimer::stage(const std::string& name) {
    const auto now = std::chrono::steady_clock::now();
    stages.push_back({name, std::chrono::duration<double>(now - last).count()});
    last = now;
}

double StageTimer::total() const {
    // A case may record its own wall time as "wall" next to finer stage figures.
    for (const auto& [name, seconds] : stages)
        if (name == "wall") return seconds;
    double sum = 0;
    for (const auto& [name, seconds] : stages) sum += seconds;
    return sum;
}

}  // namespace mend::bench

int main(int argc, char** argv) {
    if (argc < 3 || std::strcmp(argv[1], "--help") == 0) {
        std::fprintf(stderr, "usage: mend_bench CASE POINTS [HOLES]\ncases:");
        for (const auto& entry : mend::bench::cases()) std::fprintf(stderr, " %s", entry.name);
        std::fprintf(stderr, "\n");
        return 2;
    }
    const std::string name = argv[1];
    const long points = std::atol(argv[2]);
    const int holes = argc > 3 ? std::atoi(argv[3]) : 0;
    for (const auto& entry : mend::bench::cases()) {
        if (name != entry.name) continue;
        mend::bench::StageTimer timer;
        const std::string extra = entry.run(points, holes, timer);
        std::printf(
            "{\"case\": \"%s\", \"points\": %ld, \"holes\": %d, \"total_s\": %.4f, \"peak_mib\": %.1f, \"stages\": {",
            entry.name, points, holes, timer.total(), mend::bench::peakMemoryMiB());
        for (std::size_t i = 0; i < timer.stages.size(); ++i)
            std::printf("%s\"%s\": %.4f", i ? ", " : "", timer.stages[i].first.c_str(), timer.stages[i].second);
        std::printf("}%s%s}\n", extra.empty() ? "" : ", ", extra.c_str());
        return 0;
    }
    std::fprintf(stderr, "mend_bench: unknown case '%s'\n", name.c_str());
    return 2;
}
