// Vehicle dynamics, scenario validation, metrics and the safety driver.
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "sim_test_util.hpp"

namespace solar::host_sim::test {
namespace {

TEST(HostSimVehicle, TurningRadiusMatchesWheelbaseAndSteeringAngle) {
    for (const double steer : {0.1, 0.25, 0.4}) {
        CarSpec spec;
        Vehicle car(spec, {0, 0, 0});
        car.command(steer, 1.0);
        for (int i = 0; i < 2400; ++i) car.step(1.0 / 240);  // settle: lag and speed
        // Sample the circle and fit its centre from three far-apart points.
        std::vector<Pose2> pts;
        for (int i = 0; i < 3; ++i) {
            pts.push_back(car.state().pose);
            for (int k = 0; k < 120; ++k) car.step(1.0 / 240);
        }
        const double ax = pts[0].x_m, ay = pts[0].y_m, bx = pts[1].x_m, by = pts[1].y_m,
                     cx = pts[2].x_m, cy = pts[2].y_m;
        const double d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by));
        const double ux = ((ax * ax + ay * ay) * (by - cy) + (bx * bx + by * by) * (cy - ay) +
                           (cx * cx + cy * cy) * (ay - by)) /
                          d;
        const double uy = ((ax * ax + ay * ay) * (cx - bx) + (bx * bx + by * by) * (ax - cx) +
                           (cx * cx + cy * cy) * (bx - ax)) /
                          d;
        const double radius = std::hypot(ax - ux, ay - uy);
        EXPECT_NEAR(radius, spec.wheelbase_m / std::tan(steer), 0.005 * radius) << steer;
    }
}

TEST(HostSimVehicle, SteeringLagsAndIsRateLimitedAndClamped) {
    CarSpec spec;
    Vehicle car(spec, {0, 0, 0});
    car.command(5.0, 1.0);  // far beyond the limit
    car.step(0.01);
    EXPECT_LE(car.state().steer_rad, spec.steer_rate_radps * 0.01 + 1e-12);
    for (int i = 0; i < 1000; ++i) car.step(0.01);
    EXPECT_NEAR(car.state().steer_rad, spec.steer_limit_rad, 1e-6);
    EXPECT_NEAR(car.state().speed_mps, 1.0, 1e-6);
    car.command(std::nan(""), -2);
    for (int i = 0; i < 1000; ++i) car.step(0.01);
    EXPECT_NEAR(car.state().steer_rad, 0.0, 1e-6);
    EXPECT_NEAR(car.state().speed_mps, 0.0, 1e-6);
}

TEST(HostSimScenario, ShippedScenariosLoadAndClose) {
    for (const char* name : {"loop", "fork", "obstacle", "person", "lighting"}) {
        const Scenario sc = shipped(name);
        EXPECT_EQ(sc.name, name);
        EXPECT_FALSE(sc.roads.roads.empty());
    }
    const Scenario loop = shipped("loop");
    const Road& r = loop.roads.roads.front();
    const Pose2 a = r.pose_at(0), b = r.pose_at(r.length_m());
    EXPECT_LT(std::hypot(a.x_m - b.x_m, a.y_m - b.y_m), 0.01);
}

TEST(HostSimScenario, BadScenariosAreRefusedWithTheReason) {
    std::string error;
    EXPECT_FALSE(parse_scenario("{", ".", error).has_value());
    EXPECT_FALSE(error.empty());
    EXPECT_FALSE(parse_scenario(R"({"world":{"roads":[{"id":"a","segments":[["straight",5]],
        "next":{"straight":"a"}}]}})",
                                ".", error));
    EXPECT_NE(error.find("starts 5"), std::string::npos) << error;
    EXPECT_FALSE(parse_scenario(
        R"({"world":{"road":"lava","roads":[{"id":"a","segments":[["straight",5]]}]}})", ".",
        error));
    EXPECT_NE(error.find("unknown material 'lava'"), std::string::npos) << error;
    EXPECT_FALSE(parse_scenario(R"({"world":{"roads":[{"id":"a","segments":[["spiral",5]]}]}})",
                                ".", error));
    EXPECT_NE(error.find("unknown segment"), std::string::npos) << error;
    // Found by tests/fuzz (fuzz_scenario): a straight of 1e308 m overflowed its sample count
    // (undefined behaviour); worlds are bounded now, each bound with its reason.
    for (const char* seg : {R"(["straight",1e308])", R"(["arc",1e9,90])", R"(["arc",5,1e9])"}) {
        EXPECT_FALSE(parse_scenario(
            std::string(R"({"world":{"roads":[{"id":"a","segments":[)") + seg + "]}]}}", ".",
            error));
        EXPECT_NE(error.find("world.roads[a]"), std::string::npos) << error;
    }
    EXPECT_FALSE(parse_scenario(
        R"({"world":{"roads":[{"id":"a","segments":[)" + std::string(11, ' ') +
            R"(["straight",2000],["straight",2000],["straight",2000],["straight",2000],)"
            R"(["straight",2000],["straight",2000],["straight",2000],["straight",2000],)"
            R"(["straight",2000],["straight",2000],["straight",1]]}]}})",
        ".", error));
    EXPECT_NE(error.find("at most 20 km"), std::string::npos) << error;
    // ... and a seed or a camera size that is no whole number of its range (converting 1e128 to
    // an integer was undefined behaviour).
    const std::string road = R"("world":{"roads":[{"id":"a","segments":[["straight",5]]}]})";
    for (const char* bad : {R"("seed":1.2e128,)", R"("seed":-1,)", R"("seed":2.5,)",
                            R"("camera":{"width":1e300},)", R"("camera":{"height":64.5},)"}) {
        EXPECT_FALSE(parse_scenario(std::string("{") + bad + road + "}", ".", error)) << bad;
        EXPECT_NE(error.find("must be a whole number"), std::string::npos) << error;
    }
    EXPECT_TRUE(parse_scenario(R"({"seed":7,"camera":{"width":320,"height":240},)" + road + "}",
                               ".", error))
        << error;
    EXPECT_FALSE(load_scenario("/nonexistent/x.json", error));
    EXPECT_NE(error.find("cannot open"), std::string::npos);
}

TEST(HostSimMetrics, DrivingOffTheRoadIsCountedAndTheSafetyDriverPreventsIt) {
    // Nobody steering: straight ahead on the loop runs off at the first curve.
    Scenario sc = shipped("loop");
    sc.teacher.mode = TeacherSpec::Mode::kSafety;
    HostSimBoard::Devices unattended(sc, "/tmp", false);
    HostSimBoard::Devices watched(sc, "/tmp", false);
    for (int i = 0; i < 30 * 30; ++i) {
        // The "learner" holds the wheel straight at 1.2 m/s; the safety driver may take over.
        for (auto* d : {&unattended, &watched}) {
            const hal::RcSample rc = d->rc.latest();
            const bool takeover = d == &watched && d->sim.teacher().intervening();
            d->servo.write(hal::Channel::kSteering, takeover ? rc.pulse[0] : hal::PulseUs{1500});
            d->servo.write(hal::Channel::kThrottle, takeover ? rc.pulse[1] : hal::PulseUs{1700});
            d->clock.sleep_until(d->clock.now_ns() + d->sim.frame_period_ns());
        }
    }
    const Metrics lost = unattended.sim.metrics(), saved = watched.sim.metrics();
    EXPECT_GT(lost.offroad_s, 5.0);
    EXPECT_EQ(saved.offroad_s, 0.0);
    EXPECT_GE(saved.interventions, 2);
    EXPECT_NEAR(saved.autonomy_pct, (1.0 - saved.interventions * 6.0 / saved.elapsed_s) * 100,
                1e-9);
    EXPECT_LT(saved.autonomy_pct, 100.0);
}

TEST(HostSimMetrics, ACollisionIsCountedOnce) {
    Scenario sc = shipped("obstacle");
    HostSimBoard::Devices d(sc, "/tmp", false);
    // Straight down the centre line into the first cone (6 m ahead), slowly.
    for (int i = 0; i < 30 * 12; ++i) {
        d.servo.write(hal::Channel::kSteering, hal::PulseUs{1500});
        d.servo.write(hal::Channel::kThrottle, hal::PulseUs{1600});
        d.clock.sleep_until(d.clock.now_ns() + d.sim.frame_period_ns());
    }
    EXPECT_EQ(d.sim.metrics().collisions, 1);
}

}  // namespace
}  // namespace solar::host_sim::test

namespace solar::host_sim::test {
namespace {

// A T junction: the trunk ends in a left and a right turn; the left one is a dead end.
const char* kTJunction = R"({"name":"t","seed":5,"world":{"roads":[
  {"id":"trunk","start":[0,0,0],"width_m":1.2,"segments":[["straight",6]],
   "next":{"left":"l","right":"r"}},
  {"id":"l","from":"trunk","width_m":1.2,"segments":[["arc",1.5,90],["straight",4]]},
  {"id":"r","from":"trunk","width_m":1.2,"segments":[["arc",1.5,-90],["straight",8]]}]},
  "teacher":{"route":["left"]}})";

TEST(HostSimRoads, TJunctionTakesThePlannedTurnAndStopsAtADeadEnd) {
    for (const std::string turn : {"left", "right"}) {
        Scenario sc = scenario_from(kTJunction);
        sc.teacher.route = {turn};
        HostSimBoard::Devices d(sc, "/tmp", false);
        while (d.sim.now_s() < 30) drive_one_frame(d);
        const Metrics m = d.sim.metrics();
        ASSERT_EQ(m.forks.size(), 1u) << turn;
        EXPECT_EQ(m.forks[0].taken, turn);
        EXPECT_EQ(m.offroad_s, 0.0) << turn;
        // Both turns end nowhere: the teacher has stopped before the end of the road.
        EXPECT_LT(d.sim.vehicle().state().speed_mps, 0.05) << turn;
        const Road& end =
            sc.roads.roads[static_cast<std::size_t>(sc.roads.find(turn == "left" ? "l" : "r"))];
        const Pose2 stop = end.pose_at(end.length_m());
        const Pose2 car = d.sim.vehicle().centre_pose();
        EXPECT_LT(std::hypot(stop.x_m - car.x_m, stop.y_m - car.y_m), 1.5) << turn;
    }
}

TEST(HostSimGround, AnImageCanBeTheGroundTexture) {
    // A 2x2 checker PNG tiled at 10 cm per pixel as the verge.
    const std::string png = std::string(::testing::TempDir()) + "/solar_checker.png";
    cv::Mat img(2, 2, CV_8UC3, cv::Scalar(0, 0, 0));
    img.at<cv::Vec3b>(0, 0) = img.at<cv::Vec3b>(1, 1) = cv::Vec3b(250, 250, 250);
    ASSERT_TRUE(cv::imwrite(png, img));
    const Scenario sc = scenario_from(R"({"world":{"verge":{"image":")" + png +
                                      R"(","image_m_per_px":0.1},"roads":[{"id":"r","start":[0,0,0],
        "segments":[["straight",2]]}]}})");
    const Ground g(sc);
    const int dark = g.sample_luma(3.05, 3.05), bright = g.sample_luma(3.15, 3.05);
    EXPECT_NE(dark, bright);
    EXPECT_TRUE((dark < 20 && bright > 230) || (dark > 230 && bright < 20))
        << dark << " " << bright;
}

}  // namespace
}  // namespace solar::host_sim::test
