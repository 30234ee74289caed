// A simulated car with the drive firmware on it, for the loop tests: build, arm, step.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "session.hpp"
#include "solar/host_sim/scenario.hpp"

namespace solar::drive::test {

namespace dh = solar::drive::host_sim;

// The learner is large: one static instance shared by the tests of a binary.
inline Brain& brain() {
    static Brain b;
    return b;
}

// The folders temp_dir made, removed when the test program ends (a failed assertion too; only
// a crash leaves them): drive logs and models are large, and a disk left full fails every later
// test that writes.
class TempDirs {
public:
    static TempDirs& instance() {
        static TempDirs dirs;
        return dirs;
    }
    void add(const std::filesystem::path& p) { paths_.push_back(p); }
    TempDirs(const TempDirs&) = delete;
    TempDirs& operator=(const TempDirs&) = delete;
    ~TempDirs() {
        for (const auto& p : paths_) {
            std::error_code ec;
            std::filesystem::remove_all(p, ec);
        }
    }

private:
    TempDirs() = default;
    std::vector<std::filesystem::path> paths_;
};

// An empty folder under the system's temporary directory, named for the tag and the process.
inline std::string temp_dir(std::string tag) {
    std::replace(tag.begin(), tag.end(), '/', '_');  // "closed-suite/s_bends": one folder
    const auto p = std::filesystem::temp_directory_path() /
                   ("solar-drive-" + tag + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    TempDirs::instance().add(p);
    return p.string();
}

// A model file as `learn::save_model` writes each part: the pair header, the steering and the
// throttle learner (of any scalar: another build's file), and the regressions and familiarity
// left zero (a file refused for its learners' scalar or size is refused before they are read).
// Written to DIR/drive.model; returns its bytes.
template <class Steer, class Throttle>
std::vector<std::byte> write_pair_file(const std::string& dir, const Steer& steer,
                                       const Throttle& throttle) {
    const std::size_t ns =
        learn::model_bytes<Steer::kInputs, Steer::kOutputs, typename Steer::Scalar>();
    const std::size_t nt =
        learn::model_bytes<Throttle::kInputs, Throttle::kOutputs, typename Throttle::Scalar>();
    const std::array<std::uint32_t, 4> parts{static_cast<std::uint32_t>(ns),
                                             static_cast<std::uint32_t>(nt),
                                             static_cast<std::uint32_t>(Brain::kRegressionBytes),
                                             static_cast<std::uint32_t>(Brain::kFamiliarityBytes)};
    std::vector<std::byte> file(kPairHeaderBytes + ns + nt + parts[2] + parts[3]);
    std::memcpy(file.data(), kPairMagic.data(), 4);
    const std::uint16_t version = kPairVersion;
    std::memcpy(file.data() + 4, &version, 2);
    std::memcpy(file.data() + 8, parts.data(), 16);
    const std::span<std::byte> body = std::span(file).subspan(kPairHeaderBytes);
    EXPECT_EQ(learn::save_model(steer, body), ns);
    EXPECT_EQ(learn::save_model(throttle, body.subspan(ns)), nt);
    std::ofstream(dir + "/drive.model", std::ios::binary)
        .write(reinterpret_cast<const char*>(file.data()),
               static_cast<std::streamsize>(file.size()));
    return file;
}

struct Car {
    explicit Car(const std::string& scenario, double hand_over_s = 1e9, double duration_s = 120,
                 SafetyConfig safety = {}, const std::string& storage = temp_dir("car"),
                 const std::function<void(Settings&)>& tweak = {},
                 std::optional<unsigned long long> world_seed = std::nullopt) {
        std::string error;
        auto sc =
            solar::host_sim::load_scenario(solar::host_sim::resolve_scenario(scenario), error);
        EXPECT_TRUE(sc) << error;
        if (world_seed) sc->seed = *world_seed;
        sc->teacher.hand_over_s = hand_over_s;
        sc->duration_s = duration_s;
        dev = std::make_unique<dh::Devices>(std::move(*sc), storage, true);
        Settings s = dh::settings_for(*dev);
        safety.frame_period_ns = s.safety.frame_period_ns;
        s.safety = safety;
        if (tweak) tweak(s);
        settings = s;
        brain().reset();
        loop = std::make_unique<dh::Loop>(*dev, brain(), s);
        boot = loop->boot();
    }
    StepRecord step() { return last = loop->step(); }
    // Steps until the simulated time reaches t_s; returns the last record.
    StepRecord run_until(double t_s) {
        while (dev->sim.now_s() < t_s) step();
        return last;
    }
    Settings settings;
    std::unique_ptr<dh::Devices> dev;
    std::unique_ptr<dh::Loop> loop;
    BootReport boot;
    StepRecord last;
};

// The host computer on the bus: commands with an advancing counter, heartbeats likewise.
struct Host {
    std::uint8_t cmd_counter = 0, hb_counter = 0;
    double speed_limit_mps = 5.0;
    hal::CanFrame command(can::Command c) {
        c.counter = cmd_counter++ & 15;
        return can::pack(c);
    }
    hal::CanFrame keep() {
        can::Command c;
        c.speed_limit_mps = speed_limit_mps;
        return command(c);
    }
    hal::CanFrame heartbeat() {
        hal::CanFrame f = can::frame_for(can::kIdHeartbeat);
        f.data[0] = hb_counter++;
        return f;
    }
    // A few commands, one per step, so the receiver trusts the counter.
    template <class C>
    void sync(C& car) {
        for (int i = 0; i < 3; ++i) {
            car.dev->can.inject(keep());
            car.step();
        }
    }
};

// Teaches `seconds` on the loop, disarms over CAN (which saves) and returns the folder.
inline std::string taught_storage(const std::string& tag, double seconds) {
    const std::string dir = temp_dir(tag);
    Car car("loop", 1e9, 120, {}, dir);
    car.run_until(seconds);
    EXPECT_GT(car.loop->counters().lessons, 200u);
    car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
    EXPECT_TRUE(car.step().saved);
    return dir;
}

}  // namespace solar::drive::test
