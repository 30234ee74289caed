// The teacher alone drives 10 laps of loop and fork with zero off-road time and takes the
// planned branch every time; on obstacle it never touches a cone; taking over late from a careless
// driver it still steers round every obstacle; it follows the person.
#include <algorithm>
#include <filesystem>

#include "sim_test_util.hpp"

namespace solar::host_sim::test {
namespace {

Metrics drive_laps(const std::string& name, int laps, double max_s) {
    HostSimBoard::Devices d(shipped(name), "/tmp", false);
    while (d.sim.metrics().laps < laps && d.sim.now_s() < max_s) drive_one_frame(d);
    return d.sim.metrics();
}

TEST(TeacherLaps, LoopTenLapsWithoutLeavingTheRoad) {
    const Metrics m = drive_laps("loop", 10, 900);
    EXPECT_EQ(m.laps, 10);
    EXPECT_EQ(m.offroad_s, 0.0);
    EXPECT_LT(m.mean_abs_offset_m, 0.1);
    EXPECT_EQ(m.collisions, 0);
}

TEST(TeacherLaps, ForkTenLapsTakingThePlannedBranchEveryTime) {
    const Metrics m = drive_laps("fork", 10, 900);
    EXPECT_EQ(m.laps, 10);
    EXPECT_EQ(m.offroad_s, 0.0);
    ASSERT_GE(m.forks.size(), 10u);
    int left = 0, right = 0;
    for (const ForkPassage& f : m.forks) {
        EXPECT_EQ(f.taken, f.planned);
        (f.taken == "left" ? left : right)++;
    }
    EXPECT_GT(left, 0);  // the plan uses both branches
    EXPECT_GT(right, 0);
}

TEST(TeacherLaps, NearForkHoldsFromTheLeadDistanceUntilTheBranchIsKnown) {
    HostSimBoard::Devices d(shipped("fork"), "/tmp", false);
    int rising = 0, near = 0, frames = 0;
    bool was = false;
    while (d.sim.metrics().laps < 3 && d.sim.now_s() < 300) {
        drive_one_frame(d);
        const bool now = d.sim.near_fork(6.0);
        if (now && !was) {
            ++rising;
            EXPECT_EQ(d.sim.forks_passed(), static_cast<std::size_t>(rising - 1));
        }
        near += now ? 1 : 0;
        ++frames;
        was = now;
    }
    // Once per fork: the car starts on the trunk 4 m before the fork, and each lap ends there.
    EXPECT_EQ(rising, 4);
    EXPECT_EQ(d.sim.forks_passed(), 3u);
    // 6 m of a ~67 m lap plus the stretch until the branches separate: a small share.
    EXPECT_GT(near, frames / 20);
    EXPECT_LT(near, frames / 4);
}

TEST(TeacherLaps, BeforeAMergeTheNavigatorNamesTheCarsOwnSideAndTheForkOnlyAfterIt) {
    // t_junction: a 4 m trunk ends in a T; each way loops back and joins the trunk from its
    // own side (left loop at y > 0, right loop at y < 0), 4 m before the next T.
    HostSimBoard::Devices d(shipped("suite/t_junction"), "/tmp", false);
    int left = 0, right = 0, wrong = 0, fork_during_merge = 0, fork_frames = 0;
    while (d.sim.metrics().laps < 4 && d.sim.now_s() < 300) {
        drive_one_frame(d);
        const std::string side = d.sim.merge_side(3.0);
        const bool fork = d.sim.near_fork(6.0);
        fork_frames += fork ? 1 : 0;
        if (side.empty()) continue;
        fork_during_merge += fork ? 1 : 0;
        const double y_m = d.sim.vehicle().centre_pose().y_m;
        if (side == "left")
            ++left, wrong += y_m < -0.25 ? 1 : 0;  // the joint itself is at y = 0
        else
            ++right, wrong += y_m > 0.25 ? 1 : 0;
    }
    EXPECT_GT(left, 0);  // the plan takes both ways
    EXPECT_GT(right, 0);
    EXPECT_EQ(wrong, 0);
    // The trunk's fork is named on the trunk, not while the car is still merging into it.
    EXPECT_EQ(fork_during_merge, 0);
    EXPECT_GT(fork_frames, 0);
}

TEST(TeacherLaps, ObstaclesArePassedWithoutCollision) {
    const Metrics m = drive_laps("obstacle", 6, 900);
    EXPECT_EQ(m.laps, 6);
    EXPECT_EQ(m.collisions, 0);
    EXPECT_EQ(m.offroad_s, 0.0);
}

// A careless driver (the person's own lane following, blind to obstacles and weaving a little)
// drives the obstacle tracks while the person watches: each take-over comes late, about a
// metre before the cone or box, often on a bend, and the person must still steer round it.
TEST(TeacherLaps, APersonTakingOverForAnObstacleSteersRoundIt) {
    int takeovers = 0;
    double offroad_s = 0;
    for (const std::string name : {"obstacle", "suite/obstacles_bends", "suite/obstacles_straight"})
        for (unsigned long long seed = 1; seed <= 8; ++seed) {
            Scenario sc = shipped(name);
            sc.seed = seed;
            sc.teacher.hand_over_s = 0.5;  // the person watches from the start
            Scenario blind = sc;
            blind.obstacles.clear();
            blind.teacher.hand_over_s = -1;
            blind.teacher.steer_noise_rad = 0.08;  // approaches from either side
            HostSimBoard::Devices d(sc, "/tmp", false);
            Teacher careless(blind, d.sim.vehicle(), seed + 100);
            while (d.sim.metrics().laps < 3 && d.sim.now_s() < 300) {
                careless.update(d.sim.now_s(), d.sim.vehicle(), nullptr);
                const hal::RcSample sticks =
                    d.sim.teacher().intervening() ? d.rc.latest() : careless.rc(d.clock.now_ns());
                d.servo.write(hal::Channel::kSteering, sticks.pulse[0]);
                d.servo.write(hal::Channel::kThrottle, sticks.pulse[1]);
                d.clock.sleep_until(d.clock.now_ns() + d.sim.frame_period_ns());
            }
            const Metrics m = d.sim.metrics();
            EXPECT_GE(m.laps, 3) << name << " seed " << seed;
            EXPECT_EQ(m.collisions, 0) << name << " seed " << seed;
            offroad_s += m.offroad_s;
            takeovers += d.sim.teacher().interventions();
        }
    // Nearly every obstacle of every lap is a take-over: 248 of the 288 (4 a lap, 3 laps, 24
    // runs), with those for a wheel about to leave the road.
    EXPECT_GE(takeovers, 240);
    // A wheel on the verge, from the careless driver's weaving or a late pass: 0.5 s in all 24
    // runs (4.5 s, and 7 collisions, when the person looked as far ahead as in plain driving).
    EXPECT_LE(offroad_s, 0.6);
}

TEST(TeacherLaps, LightingChangesDoNotMatterToTheTeacher) {
    const Metrics m = drive_laps("lighting", 3, 600);
    EXPECT_EQ(m.laps, 3);
    EXPECT_EQ(m.offroad_s, 0.0);
}

TEST(TeacherLaps, FollowsThePersonWithinTheBand) {
    HostSimBoard::Devices d(shipped("person"), "/tmp", false);
    while (d.sim.now_s() < 120) drive_one_frame(d);
    const Metrics m = d.sim.metrics();
    EXPECT_GT(m.follow_in_band_share, 0.9);
    EXPECT_NEAR(m.mean_follow_distance_m, 1.5, 0.3);
}

// Every track of the suite loads, is rendered camera-like from its photographs, and the person
// drives it as its file says: two laps (two minutes following a person) without leaving the
// road or touching anything, every fork as planned.
TEST(SuiteTracks, ThePersonDrivesEveryTrackOfTheSuite) {
    std::vector<std::filesystem::path> tracks;
    for (const auto& e : std::filesystem::directory_iterator(scenario_dir() + "/suite"))
        if (e.path().extension() == ".json") tracks.push_back(e.path());
    std::sort(tracks.begin(), tracks.end());
    ASSERT_GE(tracks.size(), 12u);
    for (const auto& path : tracks) {
        std::string error;
        const auto sc = load_scenario(path.string(), error);
        ASSERT_TRUE(sc.has_value()) << error;
        EXPECT_FALSE(sc->description.empty()) << path;
        EXPECT_FALSE(sc->kind.empty()) << path;
        EXPECT_EQ(sc->camera.filter, CameraSpec::Filter::kArea) << path;
        HostSimBoard::Devices d(*sc, "/tmp", true);
        const bool follows = sc->teacher.mode == TeacherSpec::Mode::kFollow;
        while ((follows ? d.sim.now_s() < 120 : d.sim.metrics().laps < 2) && d.sim.now_s() < 300)
            drive_one_frame(d);
        const Metrics m = d.sim.metrics();
        EXPECT_EQ(m.offroad_s, 0.0) << path;
        EXPECT_EQ(m.collisions, 0) << path;
        if (!follows) {
            EXPECT_GE(m.laps, 2) << path;
        }
        for (const ForkPassage& f : m.forks) EXPECT_EQ(f.taken, f.planned) << path;
        if (sc->kind == "split") {
            EXPECT_GE(m.forks.size(), 2u) << path;
        }
        if (follows) {
            EXPECT_GT(m.follow_in_band_share, 0.8) << path;
        }
    }
}

// The right ways to steer at each frame (the peers dataset's labels, Simulation::alternatives) over
// two laps: what kinds appear, how far ahead, and whether the teacher's own decision is one.
struct AlternativesSeen {
    int frames = 0, fork = 0, obstacle = 0, two = 0, left_above_right = 0, teacher_within = 0;
    double max_fork_m = -1, max_obstacle_m = -1, min_obstacle_m = 1e9, max_spread_rad = 0;
};
AlternativesSeen watch_alternatives(const std::string& name) {
    HostSimBoard::Devices d(shipped(name), "/tmp", false);
    AlternativesSeen s;
    while (d.sim.metrics().laps < 2 && d.sim.now_s() < 300) {
        drive_one_frame(d);
        const Alternatives& a = d.sim.alternatives();
        ++s.frames;
        if (a.kind == Alternatives::Kind::kNone) {
            EXPECT_EQ(a.count, 0);
            continue;
        }
        EXPECT_GE(a.count, 1);
        (a.kind == Alternatives::Kind::kFork ? s.fork : s.obstacle)++;
        if (a.kind == Alternatives::Kind::kFork) {
            s.max_fork_m = std::max(s.max_fork_m, a.distance_m);
        } else {
            s.max_obstacle_m = std::max(s.max_obstacle_m, a.distance_m);
            s.min_obstacle_m = std::min(s.min_obstacle_m, a.distance_m);
        }
        if (a.count == 2) {
            ++s.two;
            s.left_above_right += a.steer_rad[0] >= a.steer_rad[1] ? 1 : 0;
            s.max_spread_rad = std::max(s.max_spread_rad, a.steer_rad[0] - a.steer_rad[1]);
        }
        // What the teacher decided (before its reaction delay and noise) is one of the ways.
        const double steer = d.sim.teacher().last_ideal().steer_rad;
        bool near = false;
        for (int i = 0; i < a.count; ++i)
            near = near || std::abs(steer - a.steer_rad[static_cast<std::size_t>(i)]) <= 1e-9;
        s.teacher_within += near ? 1 : 0;
    }
    return s;
}

TEST(TeacherAlternatives, AForkAheadOffersBothBranchesAndTheTeacherTakesOne) {
    const AlternativesSeen s = watch_alternatives("fork");
    ASSERT_GT(s.fork, 60);  // about 6 m at 1.4 m/s and 30 fps, twice
    EXPECT_EQ(s.obstacle, 0);
    EXPECT_LE(s.max_fork_m, 6.0);
    EXPECT_GT(s.max_fork_m, 5.5);
    EXPECT_EQ(s.two, s.fork);  // a Y fork: two branches
    // "left" comes first and steers further left (positive); near the split the two part by
    // more than twice the 0.1 (stick units, 0.04 rad) a prediction may miss by, so that their
    // average is right for neither.
    EXPECT_EQ(s.left_above_right, s.two);
    EXPECT_GT(s.max_spread_rad, 0.1);
    EXPECT_EQ(s.teacher_within, s.fork);
}

TEST(TeacherAlternatives, AnObstacleAheadOffersTheSidesWithRoom) {
    const AlternativesSeen s = watch_alternatives("obstacle");
    ASSERT_GT(s.obstacle, 100);  // four obstacles, about 3.5 m each at 1.3 m/s, twice
    EXPECT_EQ(s.fork, 0);
    EXPECT_LE(s.max_obstacle_m, 3.0);
    EXPECT_GE(s.min_obstacle_m, -0.5);
    EXPECT_EQ(s.two, s.obstacle);  // centred obstacles: both sides
    EXPECT_EQ(s.left_above_right, s.two);
    EXPECT_GT(s.max_spread_rad, 0.1);
    EXPECT_EQ(s.teacher_within, s.obstacle);
}

TEST(TeacherAlternatives, APlainRoadHasOneWay) {
    const AlternativesSeen s = watch_alternatives("loop");
    EXPECT_GT(s.frames, 1000);
    EXPECT_EQ(s.fork + s.obstacle, 0);
}

TEST(TeacherAlternatives, AnObstacleOffTheCentreIsPassedOnItsRoomySideOnly) {
    // The peers dataset's own track: its box stands 0.3 m left of the centre line.
    // The one way offered there is the way the teacher takes.
    HostSimBoard::Devices d(shipped("peers/holdout"), "/tmp", false);
    int one_sided = 0, teacher_within = 0;
    while (d.sim.metrics().laps < 1 && d.sim.now_s() < 120) {
        drive_one_frame(d);
        const Alternatives& a = d.sim.alternatives();
        if (a.kind != Alternatives::Kind::kObstacle || a.count != 1) continue;
        ++one_sided;
        teacher_within +=
            std::abs(d.sim.teacher().last_ideal().steer_rad - a.steer_rad[0]) <= 1e-9 ? 1 : 0;
    }
    EXPECT_GT(one_sided, 60);  // about 3.5 m at 1.3 m/s and 30 fps
    EXPECT_EQ(teacher_within, one_sided);
    EXPECT_EQ(d.sim.metrics().collisions, 0);
}

}  // namespace
}  // namespace solar::host_sim::test
