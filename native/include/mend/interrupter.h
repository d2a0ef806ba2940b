// Progress and cancellation: one type from Blender's progress bar down to OpenVDB's tools.
#pragma once

#include <openvdb/util/NullInterrupter.h>

#include <atomic>
#include <mutex>
#include <stdexcept>
#include <string>

namespace mend {

/// The interrupter every long call takes (may be null). It is OpenVDB's own base class, so the
/// same object is handed on to openvdb::tools calls unchanged.
using Interrupter = openvdb::util::NullInterrupter;

/// Thrown when an interrupter asks to stop. Nothing the caller owns has been modified.
class Cancelled : public std::runtime_error {
  public:
    Cancelled() : std::runtime_error("cancelled") {}
};

/// Throws Cancelled when the interrupter (if any) asks to stop. percent in [0, 100] or -1.
inline void throwIfInterrupted(Interrupter* interrupter, int percent = -1) {
    if (interrupter && interrupter->wasInterrupted(percent)) throw Cancelled();
}

/// Starts a named stage on construction and ends it on destruction (also on exceptions).
class StageScope {
  public:
    StageScope(Interrupter* interrupter, const char* name) : interrupter_(interrupter) {
        if (interrupter_) interrupter_->start(name);
    }
    ~StageScope() {
        if (interrupter_) interrupter_->end();
    }
    StageScope(const StageScope&) = delete;
    StageScope& operator=(const StageScope&) = delete;

  private:
    Interrupter* interrupter_;
};

/// A thread-safe interrupter that records the current stage and percentage and can be
/// cancelled from another thread: Python polls it from Blender's modal timer, the CLI prints it.
class ProgressInterrupter : public Interrupter {
  public:
    void start(const char* name = nullptr) override {
        std::lock_guard<std::mutex> lock(mutex_);
        stage_ = name ? name : "";
        percent_.store(0);
        ++stages_started_;
    }
    void end() override { percent_.store(100); }
    bool wasInterrupted(int percent = -1) override {
        if (percent >= 0) percent_.store(percent > 100 ? 100 : percent);
        return cancelled_.load(std::memory_order_relaxed);
    }

    void cancel() { cancelled_.store(true); }
    bool cancelled() const { return cancelled_.load(); }
    int percent() const { return percent_.load(); }
    int stagesStarted() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return stages_started_;
    }
    std::string stage() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return stage_;
    }

  private:
    mutable std::mutex mutex_;
    std::string stage_;
    int stages_started_ = 0;
    std::atomic<int> percent_{0};
    std::atomic<bool> cancelled_{false};
};

}  // namespace mend
