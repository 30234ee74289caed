// The soak (issue [10]): simulated driving for a long time on host_sim (HarshBoard: the car's
// own StorageFile) — taught, then driving itself with the person taking over when it errs —
// rebooted at a steady period with its model reloaded, and one of the faults of test_faults.cpp
// injected every 20 s of simulated time, chosen at random. It reports the failsafe reactions
// (max and p99 latency from when each fault became detectable), the saves and reloads, and the
// heap, descriptors and storage at every boot, and asserts: every reaction within 100 ms (p99
// and max) with its cause, every reboot loads the last good model, heap, descriptors and
// storage flat. CI runs 10 simulated minutes (a reboot every 2); README "How solar is tested"
// gives the 10-hour command (SOLAR_SOAK_MINUTES=600 SOLAR_SOAK_REBOOT_MINUTES=20).
#include <dirent.h>
#include <gtest/gtest.h>
#include <malloc.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "faulty_medium.hpp"
#include "harsh_board.hpp"

namespace solar::drive::test {
namespace {

constexpr hal::StampNs kMs = hal::kNsPerMs;

double env_or(const char* name, double fallback) {
    const char* v = std::getenv(name);
    return v ? std::atof(v) : fallback;
}

std::size_t open_descriptors() {
    std::size_t n = 0;
    if (DIR* d = ::opendir("/proc/self/fd")) {
        while (::readdir(d)) ++n;
        ::closedir(d);
    }
    return n;
}

std::uintmax_t storage_bytes(const std::string& dir) {
    std::uintmax_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir))
        if (e.is_regular_file()) n += e.file_size();
    return n;
}

enum class Fault : std::uint8_t {
    kCameraStall,
    kCameraRepeats,
    kCameraLate,
    kCameraResized,
    kRcDropout,
    kRcGlitches,
    kPause,
    kBusOff,
    kCardFull,
    kPowerCutWhileSaving,
    kCount
};
constexpr const char* kFaultNames[] = {
    "camera stall", "camera repeats", "camera late", "camera resized", "RC dropout",
    "RC glitches",  "loop paused",    "CAN bus-off", "card full",      "power cut while saving"};

struct Report {
    std::vector<double> latency_ms;  // failsafe reactions, from when each fault was detectable
    std::array<int, static_cast<std::size_t>(Fault::kCount)> injected{};
    std::uint64_t saves = 0, save_failures = 0, reloads = 0, boots = 0, lessons = 0;
    std::vector<std::size_t> heap_bytes, heap_end_bytes, descriptors;
    std::vector<std::uintmax_t> storage;
};

class Soak {
public:
    Soak(const std::string& dir, std::uint32_t seed) : dir_(dir), rng_(seed) {}

    // Drives one boot's worth of simulated time (cut short by a power cut); returns the
    // simulated seconds driven.
    double boot_cycle(double seconds, bool first, Report& rep) {
        g_medium = {};
        Faults f;
        f.file_ops = &kFaultyOps;
        // Taught for a minute on the first boot, for 10 s after a reboot (its model loaded).
        car_ = std::make_unique<HarshCar>("loop", f, first ? 60.0 : 10.0, dir_);
        ++rep.boots;
        if (!first) {
            EXPECT_EQ(car_->boot.steer.state, ModelState::kLoaded) << "boot " << rep.boots;
            EXPECT_EQ(brain().steer.samples(), saved_lessons_) << "the last good model";
            if (car_->boot.steer.state == ModelState::kLoaded) ++rep.reloads;
        }
        rep.heap_bytes.push_back(mallinfo2().uordblks);
        rep.descriptors.push_back(open_descriptors());
        storage_noted_ = false;
        rep_ = &rep;
        const double end_s = seconds;
        double next_fault_s = 15 + std::uniform_real_distribution<double>(0, 5)(rng_);
        while (car_->dev->sim.now_s() < end_s) {
            step();
            if (car_->dev->sim.now_s() < next_fault_s) continue;
            next_fault_s += 20;
            const auto fault = static_cast<Fault>(rng_() % static_cast<unsigned>(Fault::kCount));
            ++rep.injected[static_cast<std::size_t>(fault)];
            if (!inject(fault, rep)) break;  // a power cut: this boot is over
        }
        const LoopCounters& c = car_->loop->counters();
        rep.heap_end_bytes.push_back(mallinfo2().uordblks);
        rep.saves += c.saves;
        rep.save_failures += c.save_failures;
        rep.lessons += c.lessons;
        const double driven_s = car_->dev->sim.now_s();
        car_.reset();  // the program ends (or the power went)
        return driven_s;
    }

private:
    StepRecord step() {
        const StepRecord r = car_->step();
        if (r.saved) {
            saved_lessons_ = brain().steer.samples();
            // The storage once this boot's first save is done (it replaces what a power cut
            // may have left half-written).
            if (!storage_noted_) rep_->storage.push_back(storage_bytes(dir_));
            storage_noted_ = true;
        }
        return r;
    }
    // Steps until a failsafe (at most 2 s): its latency from `detectable_ns`, with its cause.
    std::optional<double> failsafe_after(hal::StampNs detectable_ns, FailsafeCause cause) {
        const hal::StampNs until = car_->dev->sim.now_ns() + 2 * hal::kNsPerS;
        while (car_->dev->sim.now_ns() < until) {
            const StepRecord r = step();
            if (r.mode == Mode::kFailsafe) {
                EXPECT_TRUE(car_->servos_neutral());
                // A car lost in auto may fail safe for that first (low confidence).
                EXPECT_TRUE(r.cause == cause || r.cause == FailsafeCause::kLowConfidence)
                    << "cause " << static_cast<int>(r.cause);
                return static_cast<double>(r.stamp_ns - detectable_ns) / 1e6;
            }
        }
        return std::nullopt;
    }
    void run_for(double s) {
        const double until = car_->dev->sim.now_s() + s;
        while (car_->dev->sim.now_s() < until) step();
    }
    // The person's switch to "disarmed" for a moment, then back: re-armed after a failsafe.
    void rearm() {
        car_->faults.mode_switch_us = 1000;
        run_for(0.2);
        car_->faults.mode_switch_us.reset();
        run_for(0.2);
    }
    void expect_reaction(std::optional<double> latency_ms, Fault fault, Report& rep) {
        const char* name = kFaultNames[static_cast<std::size_t>(fault)];
        ASSERT_TRUE(latency_ms.has_value()) << name << ": no failsafe";
        // A glitch's detectable time is counted from the sample before it: up to a frame early.
        EXPECT_GE(*latency_ms, fault == Fault::kRcGlitches ? -40.0 : 0.0) << name;
        rep.latency_ms.push_back(std::max(*latency_ms, 0.0));
    }

    // Injects one fault, waits for the car's reaction, clears it and lets the person recover.
    bool inject(Fault fault, Report& rep) {
        Faults& f = car_->faults;
        hs::Simulation& sim = car_->dev->sim;
        const auto& safety = car_->settings.safety;
        const bool armed = car_->last.mode != Mode::kDisarmed && car_->last.mode != Mode::kFailsafe;
        const hal::StampNs now = sim.now_ns();
        const hal::StampNs last_frame = sim.frame_stamp_ns();
        switch (fault) {
            case Fault::kCameraStall:
            case Fault::kCameraRepeats:
            case Fault::kCameraLate:
            case Fault::kCameraResized: {
                if (fault == Fault::kCameraStall) sim.set_camera_stalled(true);
                if (fault == Fault::kCameraRepeats) f.camera_repeats = true;
                if (fault == Fault::kCameraLate) f.camera_delay_ns = 200 * kMs;
                if (fault == Fault::kCameraResized) f.camera_half_size = true;
                const hal::StampNs detectable =
                    fault == Fault::kCameraLate ? now : last_frame + safety.camera_timeout_ns;
                if (armed)
                    expect_reaction(
                        failsafe_after(std::max(detectable, now), FailsafeCause::kStaleCamera),
                        fault, rep);
                run_for(0.5);
                sim.set_camera_stalled(false);
                f.camera_repeats = f.camera_half_size = false;
                f.camera_delay_ns = 0;
                break;
            }
            case Fault::kRcDropout:
                f.rc_dropped = true;
                if (armed) expect_reaction(failsafe_after(now, FailsafeCause::kRcLost), fault, rep);
                run_for(0.3);
                f.rc_dropped = false;
                break;
            case Fault::kRcGlitches:
                f.steer_stick_us = 2900;
                if (armed)
                    expect_reaction(
                        failsafe_after(now + safety.rc_timeout_ns, FailsafeCause::kRcLost), fault,
                        rep);
                f.steer_stick_us.reset();
                break;
            case Fault::kPause: {
                sim.advance_to(now + hal::kNsPerS);
                const hal::StampNs resumed = sim.now_ns();
                if (armed)
                    expect_reaction(failsafe_after(resumed, FailsafeCause::kLoopOverrun), fault,
                                    rep);
                break;
            }
            case Fault::kBusOff: {  // an RC car needs no bus: it drives on, telemetry not sent
                f.can_bus_off = true;
                const std::uint64_t failed = car_->loop->counters().can_tx_failures;
                run_for(1.0);
                EXPECT_GT(car_->loop->counters().can_tx_failures, failed);
                if (armed) {
                    EXPECT_NE(car_->last.mode, Mode::kDisarmed);
                }
                f.can_bus_off = false;
                break;
            }
            case Fault::kCardFull:  // the next save (within 30 s) fails, counted; driving goes on
                g_medium = {FailAt::kWrite, ENOSPC};
                run_for(1.0);
                break;
            case Fault::kPowerCutWhileSaving: {
                // Disarm (the car saves), the power going after a random byte of the model.
                g_medium = {};
                g_medium.cut_at_byte = static_cast<long long>(rng_() % Brain::kBufferBytes);
                f.mode_switch_us = 1000;
                run_for(0.3);
                return false;
            }
            case Fault::kCount:
                break;
        }
        if (fault != Fault::kCardFull) g_medium = {};
        if (car_->last.mode == Mode::kFailsafe) rearm();
        return true;
    }

    std::string dir_;
    std::mt19937 rng_;
    std::unique_ptr<HarshCar> car_;
    std::uint64_t saved_lessons_ = 0;
    bool storage_noted_ = false;
    Report* rep_ = nullptr;
};

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
}

TEST(Soak, DrivesRebootsAndSurvivesFaultsWithFlatResources) {
    const double minutes = env_or("SOLAR_SOAK_MINUTES", 10);
    const double reboot_minutes = env_or("SOLAR_SOAK_REBOOT_MINUTES", 2);
    const auto seed = static_cast<std::uint32_t>(env_or("SOLAR_SOAK_SEED", 1));
    ASSERT_GT(minutes, 0);
    ASSERT_GT(reboot_minutes, 0.5);
    const std::string dir = temp_dir("soak");
    Soak soak(dir, seed);
    Report rep;
    double done_s = 0;
    while (done_s < minutes * 60 - 1) {
        const double cycle_s = std::min(reboot_minutes * 60, minutes * 60 - done_s);
        done_s += soak.boot_cycle(cycle_s, rep.boots == 0, rep);  // a power cut: a reboot sooner
    }

    std::printf("soak: %.0f simulated minutes, %llu boots (%llu reloaded the model), seed %u\n",
                minutes, static_cast<unsigned long long>(rep.boots),
                static_cast<unsigned long long>(rep.reloads), seed);
    for (std::size_t i = 0; i < rep.injected.size(); ++i)
        std::printf("  %-24s injected %d\n", kFaultNames[i], rep.injected[i]);
    std::printf("  failsafe reactions %zu: max %.1f ms, p99 %.1f ms, median %.1f ms\n",
                rep.latency_ms.size(),
                rep.latency_ms.empty()
                    ? 0.0
                    : *std::max_element(rep.latency_ms.begin(), rep.latency_ms.end()),
                percentile(rep.latency_ms, 0.99), percentile(rep.latency_ms, 0.5));
    std::printf("  saves %llu, failed saves %llu, lessons %llu\n",
                static_cast<unsigned long long>(rep.saves),
                static_cast<unsigned long long>(rep.save_failures),
                static_cast<unsigned long long>(rep.lessons));
    const auto range = [](const auto& v) {
        const auto [lo, hi] = std::minmax_element(v.begin() + (v.size() > 1 ? 1 : 0), v.end());
        return std::make_pair(*lo, *hi);
    };
    const auto [heap_lo, heap_hi] = range(rep.heap_bytes);
    const auto [end_lo, end_hi] = range(rep.heap_end_bytes);
    const auto [fd_lo, fd_hi] = range(rep.descriptors);
    ASSERT_GE(rep.storage.size(), 2u);
    const auto [st_lo, st_hi] = range(rep.storage);
    std::printf(
        "  at each boot after the first: heap %zu..%zu bytes (at each shutdown %zu..%zu), "
        "descriptors %zu..%zu; storage after each boot's first save %ju..%ju bytes\n",
        heap_lo, heap_hi, end_lo, end_hi, fd_lo, fd_hi, st_lo, st_hi);

    ASSERT_GE(rep.boots, 2u);
    EXPECT_EQ(rep.reloads, rep.boots - 1) << "every reboot loads the last good model";
    EXPECT_FALSE(rep.latency_ms.empty());
    EXPECT_LE(percentile(rep.latency_ms, 0.99), 100.0);
    EXPECT_LE(*std::max_element(rep.latency_ms.begin(), rep.latency_ms.end()), 100.0);
    EXPECT_GT(rep.saves, 0u);
    // Flat: the same at every boot after the first (which warms the allocator and writes the
    // first model): descriptors exactly, storage exactly (the model file, nothing left aside or
    // half-written), the heap within 64 KiB (the allocator's own bookkeeping).
    EXPECT_EQ(fd_lo, fd_hi);
    EXPECT_EQ(st_lo, st_hi);
    EXPECT_LE(heap_hi - heap_lo, std::size_t{64} * 1024);
    EXPECT_LE(end_hi - end_lo, std::size_t{64} * 1024);
}

}  // namespace
}  // namespace solar::drive::test
