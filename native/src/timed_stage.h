// A stage that is timed and reported by name (private to native/src: the fill's and the mesh
// fill's stage tables).
#pragma once

#include "mend/interrupter.h"
#include "mend/pipeline.h"

#include <chrono>
#include <vector>

namespace mend {

/// Times one stage (seconds, appended to `timings` when it ends) and reports it to the
/// interrupter by name.
class TimedStage {
  public:
    TimedStage(std::vector<StageTiming>& timings, Interrupter* interrupter, const char* name)
        : timings_(timings), scope_(interrupter, name), name_(name), start_(std::chrono::steady_clock::now()) {}
    ~TimedStage() {
        timings_.push_back({name_, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count()});
    }
    TimedStage(const TimedStage&) = delete;
    TimedStage& operator=(const TimedStage&) = delete;

  private:
    std::vector<StageTiming>& timings_;
    StageScope scope_;
    const char* name_;
    std::chrono::steady_clock::time_point start_;
};

}  // namespace mend
