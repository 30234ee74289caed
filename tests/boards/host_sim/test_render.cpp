// Camera geometry: symmetry, the way the road shifts, where the horizon is; determinism.
#include <cmath>
#include <vector>

#include "sim_test_util.hpp"

namespace solar::host_sim::test {
namespace {

std::vector<std::uint8_t> view(const Simulation& sim) {
    const auto& c = sim.scenario().camera;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(c.width * c.height));
    sim.render_view(img.data(), false);
    return img;
}

// Mean column of dark (road) pixels in one image row.
double road_centre_column(const std::vector<std::uint8_t>& img, int w, int row) {
    double sum = 0, n = 0;
    for (int u = 0; u < w; ++u)
        if (img[static_cast<std::size_t>(row * w + u)] < 100) sum += u + 0.5, n += 1;
    return n > 0 ? sum / n : -1;
}

TEST(HostSimCamera, StraightRoadFromItsCentreIsLeftRightSymmetric) {
    Simulation sim(scenario_from(straight_road_json()), false);
    const int w = sim.renderer().width(), h = sim.renderer().height();
    const auto img = view(sim);
    double diff = 0;
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w / 2; ++u)
            diff += std::abs(img[static_cast<std::size_t>(v * w + u)] -
                             img[static_cast<std::size_t>(v * w + (w - 1 - u))]);
    EXPECT_LT(diff / (w * h / 2), 1.0);  // grey levels per pixel
    EXPECT_NEAR(road_centre_column(img, w, h - 1), w / 2.0, 0.5);
}

TEST(HostSimCamera, RoadShiftsRightWhenTheCarMovesLeft) {
    Simulation sim(scenario_from(straight_road_json()), false);
    const int w = sim.renderer().width();
    // A row about 1.2 m ahead, where both road edges are in view.
    const int row = static_cast<int>(sim.renderer().horizon_row()) + 15;
    const double centred = road_centre_column(view(sim), w, row);
    EXPECT_NEAR(centred, w / 2.0, 0.5);
    sim.vehicle().set_pose({0, 0.2, 0});  // 0.2 m to the left of the centre line
    const double left = road_centre_column(view(sim), w, row);
    sim.vehicle().set_pose({0, -0.2, 0});
    const double right = road_centre_column(view(sim), w, row);
    EXPECT_GT(left, centred + 5);
    EXPECT_LT(right, centred - 5);
    EXPECT_NEAR(left - centred, centred - right, 1.0);
}

TEST(HostSimCamera, HorizonIsWhereThePitchSays) {
    for (const double pitch : {15.0, 20.0, 25.0}) {
        Simulation sim(scenario_from(straight_road_json(1.0, pitch)), false);
        const int w = sim.renderer().width(), h = sim.renderer().height();
        const double f = w / 2.0 / std::tan(45.0 * M_PI / 180);
        const double expected = h / 2.0 - f * std::tan(pitch * M_PI / 180);
        EXPECT_NEAR(sim.renderer().horizon_row(), expected, 1e-9);
        // The first rows below the horizon see ground (haze-tinted), the rows above see sky.
        const auto img = view(sim);
        const int col = 5;  // off the road, on the verge
        const int above = static_cast<int>(std::floor(expected)) - 1;
        const int below = static_cast<int>(std::ceil(expected)) + 1;
        EXPECT_GT(img[static_cast<std::size_t>(above * w + col)], 188) << pitch;
        // Ground just below the horizon is hazy; a few rows further it is the verge's 140.
        EXPECT_NEAR(img[static_cast<std::size_t>((below + 12) * w + col)], 140, 20) << pitch;
        EXPECT_LT(img[static_cast<std::size_t>((h - 1) * w + col)], 150);
    }
}

TEST(HostSimCamera, ProjectionAndRaysAgree) {
    Simulation sim(scenario_from(straight_road_json()), false);
    double u = 0, v = 0;
    ASSERT_TRUE(sim.renderer().project(3.0, 0.0, 0.0, u, v));
    EXPECT_NEAR(u, 80.0, 1e-9);
    EXPECT_GT(v, sim.renderer().horizon_row());
    EXPECT_FALSE(sim.renderer().project(-1.0, 0.0, 0.0, u, v));  // behind the camera
}

TEST(HostSimDeterminism, SameSeedGivesBitIdenticalFramesAndTrajectory) {
    auto run = [](std::vector<std::uint8_t>& frames, std::vector<Pose2>& poses) {
        HostSimBoard::Devices d(shipped("obstacle"), "/tmp", true);
        for (int i = 0; i < 150; ++i) {
            drive_one_frame(d);
            const auto f = d.camera.try_latest();
            ASSERT_TRUE(f.has_value());
            frames.insert(frames.end(), f->data, f->data + f->stride_bytes * f->height);
            poses.push_back(d.sim.vehicle().state().pose);
        }
    };
    std::vector<std::uint8_t> fa, fb;
    std::vector<Pose2> pa, pb;
    run(fa, pa);
    run(fb, pb);
    ASSERT_EQ(fa.size(), fb.size());
    EXPECT_TRUE(fa == fb);
    ASSERT_EQ(pa.size(), pb.size());
    for (std::size_t i = 0; i < pa.size(); ++i) {
        EXPECT_EQ(pa[i].x_m, pb[i].x_m);
        EXPECT_EQ(pa[i].y_m, pb[i].y_m);
        EXPECT_EQ(pa[i].heading_rad, pb[i].heading_rad);
    }
    EXPECT_GT(pa.back().x_m - pa.front().x_m, 3.0);  // it did drive
}

TEST(HostSimCamera, FramesArriveInLockstepAndAStalledCameraTimesOut) {
    HostSimBoard::Devices d(shipped("loop"), "/tmp", true);
    std::uint64_t last_seq = 0;
    hal::StampNs last_stamp = -1;
    for (int i = 0; i < 10; ++i) {
        const auto f = d.camera.wait_latest(d.clock.now_ns() + 100 * hal::kNsPerMs);
        ASSERT_TRUE(f.has_value());
        EXPECT_EQ(f->width, 160);
        EXPECT_EQ(f->height, 120);
        EXPECT_EQ(f->format,
                  hal::PixelFormat::kRgb8);  // the shipped road scenarios use an RGB camera
        EXPECT_EQ(f->stride_bytes, 160 * 3);
        if (last_stamp >= 0) {
            EXPECT_EQ(f->sequence, last_seq + 1);
            EXPECT_NEAR(static_cast<double>(f->stamp_ns - last_stamp), 1e9 / 30, 5e6);
        }
        last_seq = f->sequence;
        last_stamp = f->stamp_ns;
    }
    d.sim.set_camera_stalled(true);
    const hal::StampNs deadline = d.clock.now_ns() + 150 * hal::kNsPerMs;
    EXPECT_FALSE(d.camera.wait_latest(deadline).has_value());
    EXPECT_GE(d.clock.now_ns(), deadline - Simulation::kPhysicsStepNs);
}

}  // namespace
}  // namespace solar::host_sim::test
