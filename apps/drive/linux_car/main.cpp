// solar-drive on the car computer: loads /etc/solar/car.toml, opens the devices, runs the
// self-test's pre-arm checks (a failed one refuses arming, says which and exits 3 so that
// systemd restarts it and checks again), then drives until SIGTERM/SIGINT, printing mode
// changes and failsafes; tells systemd when it is ready; at the end neutral, then the save.
// Built with SOLAR_FIXED_LEARNER it is solar-drive-fixed: the learner in q16_16 (config.hpp).
#include <CLI/CLI.hpp>
#include <array>
#include <csignal>
#include <cstdio>

#include "checks.hpp"
#include "drive/drive_loop.hpp"

namespace {
using solar::hal::kNsPerS;
namespace drive = solar::drive;
namespace lc = solar::linux_car;
namespace learn = solar::learn;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
    g_stop = 1;
}

lc::CarConfig g_cfg = lc::kDefaultCar;
drive::Brain g_brain;        // the learner: static storage
drive::Follower g_follower;  // person following by a tracked box (1.2 MB), if configured
std::array<char, 256> g_refusal{};

const char* bus_state_name(solar::hal::BusState s) {
    switch (s) {
        case solar::hal::BusState::kActive:
            return "error-active";
        case solar::hal::BusState::kWarning:
            return "warning";
        case solar::hal::BusState::kPassive:
            return "error-passive";
        case solar::hal::BusState::kBusOff:
            return "bus-off";
    }
    return "unknown";
}

drive::Settings settings_for(const lc::CarConfig& c) {
    drive::Settings s;
    s.safety = drive::SafetyConfig::for_frame_period(kNsPerS / c.camera_fps);
    s.roi_top_row = c.roi_top_row;
    s.steer_limit_rad = c.steer_limit_rad;
    s.max_speed_mps = c.max_speed_mps;
    s.safety.heartbeat_required = c.heartbeat_required;
    s.safety.heartbeat_timeout_ns = c.heartbeat_timeout_ms * solar::hal::kNsPerMs;
    s.follow.enabled = c.follow_tracker;
    s.follow.start_box = {c.follow_start_box_px[0], c.follow_start_box_px[1],
                          c.follow_start_box_px[2], c.follow_start_box_px[3]};
    s.follow.lost_distance = static_cast<float>(c.follow_lost_distance);
    if (c.rc_kind == lc::RcKind::kCanBridge) {  // a gamepad's pulses are 1000..2000 by design
        s.rc_steer = c.rc_steer;
        s.rc_throttle = c.rc_throttle;
    }
    return s;
}
}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"solar-drive: the road follower on the car computer"};
    std::string config = "/etc/solar/car.toml";
    long long max_steps = 0;
    app.add_option("--config", config, "the car's configuration file")->capture_default_str();
    app.add_option("--steps", max_steps, "stop after this many loop steps (0: run until a signal)");
    CLI11_PARSE(app, argc, argv);
    if (const std::string e = lc::load_car_config(config, g_cfg); !e.empty()) {
        std::fprintf(stderr, "solar-drive: %s\n", e.c_str());
        return 2;
    }
    std::signal(SIGTERM, on_signal);
    std::signal(SIGINT, on_signal);

    static lc::LinuxCarBoard::Devices dev(g_cfg);
    solar::selftest::Context ctx = solar::selftest::open_devices(dev, g_cfg);
    std::printf("solar-drive: pre-arm checks\n");
    const auto checks = solar::selftest::run_checks(ctx, true, stdout);
    static drive::DriveLoop<lc::LinuxCarBoard> loop(dev, g_brain, settings_for(g_cfg));
    if (g_cfg.follow_tracker) loop.use_follower(g_follower);
    if (checks.mandatory_failed > 0) {
        // Refused: the car never arms in this run. It exits (3) so that systemd, which restarts
        // it, runs the checks again: a gamepad paired or a camera plugged in later is found.
        std::size_t n = 0;
        for (int i = 0; i < checks.mandatory_failed; ++i) {
            const auto name = checks.failed_names[static_cast<std::size_t>(i)];
            n += static_cast<std::size_t>(std::snprintf(
                g_refusal.data() + n, g_refusal.size() - n, "%s%.*s",
                i ? ", " : "pre-arm check failed: ", static_cast<int>(name.size()), name.data()));
            if (n >= g_refusal.size()) break;
        }
        loop.refuse(g_refusal.data());
        (void)loop.boot();  // neutral outputs
        std::printf("solar-drive: REFUSES TO ARM\nsolar-drive: refused: %s\n", g_refusal.data());
        std::fflush(stdout);
        return 3;
    }
    // The watchdog's countdown starts now that the loop is about to kick it every step.
    if (!g_cfg.watchdog_device.empty() && dev.watchdog.open() != solar::hal::Status::kOk)
        std::printf("solar-drive: %s cannot open: driving without it\n",
                    g_cfg.watchdog_device.c_str());
    const drive::BootReport boot = loop.boot();
    // A refused model says why (its own fault, its partner's, or its regressions' or
    // familiarity's: a pair or nothing), what this build's learner is when that is the cause,
    // and where the file was put aside.
    std::array<char, 192> model{};
    learn::LoadError why = learn::LoadError::kOk;
    for (const learn::LoadError e :
         {boot.steer.error, boot.throttle.error, boot.regression_error, boot.familiarity_error})
        if (why == learn::LoadError::kOk) why = e;
    if (boot.steer.state == drive::ModelState::kRefused)
        std::snprintf(
            model.data(), model.size(), "refused (%s%s%s, %s%s)", learn::to_string(why).data(),
            why == learn::LoadError::kScalarMismatch ? ": this build learns in " : "",
            why == learn::LoadError::kScalarMismatch
                ? learn::to_string(learn::scalar_format_of<drive::config::LearnerScalar>()).data()
                : "",
            boot.steer.kept_name().empty() ? "not kept" : "kept as ",
            boot.steer.kept_name().data());
    else
        std::snprintf(model.data(), model.size(), "%s", drive::to_string(boot.steer.state).data());
    std::printf(
        "solar-drive: model %s (regressions %s, familiarity %s%s%s), %s\n", model.data(),
        boot.regression_loaded ? "loaded" : "empty", boot.familiarity_loaded ? "loaded" : "empty",
        boot.power_adopted ? "; taught with another divergence power, read with this build's" : "",
        boot.rates_adopted ? "; taught with other learning rates, learns with this build's" : "",
        boot.ok() ? "may arm" : "REFUSES TO ARM");
    if (!boot.ok())
        std::printf("solar-drive: refused: %.*s\n", static_cast<int>(boot.refused.size()),
                    boot.refused.data());
    std::fflush(stdout);
    dev.watchdog.systemd().send("READY=1");

    drive::Mode mode = drive::Mode::kDisarmed;
    drive::FailsafeCause cause = drive::FailsafeCause::kNone;
    drive::can::RoutePrior route = drive::can::RoutePrior::kNone;
    bool follow_lost = false, follow_trusted = false;
    std::uint32_t camera_reopens = dev.camera.reopens();
    solar::hal::BusState bus_state = dev.can.state();
    solar::hal::StampNs last_frame_ns = dev.clock.now_ns();
    bool said_resized = false;
    for (long long step = 0; !g_stop && (max_steps == 0 || step < max_steps); ++step) {
        const drive::StepRecord r = loop.step();
        const double t_s = static_cast<double>(r.stamp_ns) * 1e-9;
        if (r.mode != mode || r.cause != cause) {
            if (r.mode == drive::Mode::kFailsafe)
                std::printf("solar-drive: %.3f s failsafe cause %d, %.0f ms after the last frame\n",
                            t_s, static_cast<int>(r.cause),
                            static_cast<double>(r.stamp_ns - last_frame_ns) * 1e-6);
            else
                std::printf("solar-drive: %.3f s mode %s\n", t_s, drive::to_string(r.mode).data());
            std::fflush(stdout);
            mode = r.mode;
            cause = r.cause;
        }
        if (r.follow_lost != follow_lost || r.follow_trusted != follow_trusted) {
            if (r.follow_lost && !follow_lost)
                std::printf(
                    "solar-drive: %.3f s follow: the person is lost (tracker distance %.2f)\n", t_s,
                    static_cast<double>(g_follower.last().distance));
            else if (r.follow_trusted && !follow_trusted && !r.follow_lost)
                std::printf("solar-drive: %.3f s follow: tracking the person\n", t_s);
            std::fflush(stdout);
            follow_lost = r.follow_lost;
            follow_trusted = r.follow_trusted;
        }
        if (r.route != route) {
            std::printf("solar-drive: %.3f s route prior %d\n", t_s, static_cast<int>(r.route));
            std::fflush(stdout);
            route = r.route;
        }
        if (dev.camera.reopens() != camera_reopens) {
            camera_reopens = dev.camera.reopens();
            std::printf("solar-drive: %.3f s camera reopened (%dx%d)\n", t_s, dev.camera.width(),
                        dev.camera.height());
            std::fflush(stdout);
        }
        if (dev.can.state() != bus_state) {
            bus_state = dev.can.state();
            std::printf("solar-drive: %.3f s CAN bus %s (bus errors %u)\n", t_s,
                        bus_state_name(bus_state), dev.can.counters().bus_errors);
            std::fflush(stdout);
        }
        if (r.have_frame) last_frame_ns = loop.frame()->stamp_ns;
        if (loop.counters().resized_frames > 0 && !said_resized) {
            said_resized = true;
            std::printf(
                "solar-drive: %.3f s the camera's frames are %dx%d now, not the size the "
                "car started with: it will not drive on them (restart to adopt it)\n",
                t_s, dev.camera.width(), dev.camera.height());
            std::fflush(stdout);
        }
    }
    dev.watchdog.systemd().send("STOPPING=1");
    const auto& n = loop.counters();
    const bool saved = loop.shutdown(dev.clock.now_ns());  // neutral, then the save
    std::printf(
        "solar-drive: stopped: %llu steps, %llu frames, %llu lessons, %llu saves; final save %s\n",
        static_cast<unsigned long long>(n.steps), static_cast<unsigned long long>(n.frames),
        static_cast<unsigned long long>(n.lessons), static_cast<unsigned long long>(n.saves),
        saved ? "written" : "not written");
    return 0;
}
