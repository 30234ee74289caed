// Closed loop on host_sim (label sim): teach for 60 s, then laps with the person watching as
// safety driver, on the shipped scenarios and on tracks of the suite. Figures count the car's own
// driving (autonomous time, the safety driver's steps excluded where it matters), interventions are
// bounded, and every claim holds on three world seeds: the scenario's own and seeds 1 and 2.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>

#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

const std::vector<std::optional<unsigned long long>> kSeeds{std::nullopt, 1, 2};

std::string seed_name(const std::optional<unsigned long long>& s) {
    return s ? "seed " + std::to_string(*s) : "shipped seed";
}

// 60 s of teaching on a bundled scenario, then `laps` laps (or `auto_s` seconds) on its own;
// `route`: the navigator's plan (empty: the taught one).
dh::SessionResult drive(const std::string& scenario, std::optional<unsigned long long> seed,
                        int laps, double auto_s = 0, std::vector<std::string> route = {},
                        bool route_priors = true, bool follow_tracker = false) {
    dh::SessionOptions o;
    o.follow_tracker = follow_tracker;
    o.route = std::move(route);
    o.route_priors = route_priors;
    o.scenario = scenario;
    o.seed = seed;
    o.teach_s = 60;
    o.laps = laps;
    o.auto_s = auto_s;
    o.storage_dir = temp_dir("closed-" + scenario);
    o.trace = false;
    dh::SessionResult r = dh::run_session(o, brain());
    // The safety model never stops a healthy car on its road (the lost failsafe included).
    EXPECT_EQ(r.failsafe_steps, 0u) << scenario << ", " << seed_name(seed);
    return r;
}

// Two ways at once, far apart and near-equal (a cone ahead: pass it, or straight on), ask for
// supervision: with the rule on the flag is up more often than with it off, and up on every
// step from the third after the window first holds ambiguity_frames such frames. Where a route
// prior picks the way (t_junction), the rule says nothing: the flag is the same with it off,
// though two ways filled the window there too.
struct WaysRun {
    int flagged = 0, two_ways = 0, windows = 0, caught = 0, missed = 0;
};
WaysRun drive_with_two_ways(const std::string& track, std::optional<unsigned long long> seed,
                            bool rule_on, std::optional<can::RoutePrior> route) {
    Car car(
        track, 60, 200, {}, temp_dir("ways"),
        [&](Settings& s) {
            if (!rule_on) s.ambiguity_frames = 0;
        },
        seed);
    const Settings rule;  // the defaults, for the test's own count
    car.run_until(60.5);
    Host host;
    host.sync(car);
    WaysRun w;
    std::uint32_t bits = 0;
    int run = 0;
    while (car.dev->sim.now_s() < 100) {
        can::Command c;
        c.speed_limit_mps = host.speed_limit_mps;
        if (route) c.route = *route;
        car.dev->can.inject(host.command(c));
        const StepRecord r = car.step();
        bool two = false;
        for (int i = 1; r.predicted && i < r.n_modes; ++i) {  // modes come strongest first
            const auto u = static_cast<std::size_t>(i);
            two = two || (r.mode_evidence[u] >=
                              static_cast<float>(rule.ambiguity_ratio) * r.mode_evidence[0] &&
                          std::abs(r.mode_steer[u] - r.mode_steer[0]) >=
                              static_cast<float>(rule.ambiguity_spread));
        }
        bits = (bits << 1 | (two ? 1u : 0u)) & ((1u << rule.ambiguity_window) - 1);
        const bool window = std::popcount(bits) >= rule.ambiguity_frames;
        if (r.mode != Mode::kAutoFull) continue;
        w.flagged += r.needs_supervision ? 1 : 0;
        w.two_ways += two ? 1 : 0;
        w.windows += window ? 1 : 0;
        run = window ? run + 1 : 0;
        if (run >= 3) (r.needs_supervision ? w.caught : w.missed) += 1;
    }
    return w;
}

TEST(ClosedLoop, TwoWaysAtOnceAskForHelpUnlessARoutePriorPicksOne) {
    int windows = 0, prior_windows = 0;
    for (const auto& seed : kSeeds) {
        const WaysRun on = drive_with_two_ways("suite/obstacles_straight", seed, true, {});
        const WaysRun off = drive_with_two_ways("suite/obstacles_straight", seed, false, {});
        if (on.windows > 0) {  // not every world puts the car between two ways in 40 s
            EXPECT_GT(on.caught, 0) << seed_name(seed);
            EXPECT_GT(on.flagged, off.flagged) << seed_name(seed);
        } else {
            EXPECT_EQ(on.flagged, off.flagged) << seed_name(seed);
        }
        EXPECT_EQ(on.missed, 0) << seed_name(seed);
        windows += on.windows;
        const WaysRun prior_on =
            drive_with_two_ways("suite/t_junction", seed, true, can::RoutePrior::kLeft);
        const WaysRun prior_off =
            drive_with_two_ways("suite/t_junction", seed, false, can::RoutePrior::kLeft);
        EXPECT_EQ(prior_on.flagged, prior_off.flagged) << seed_name(seed);
        prior_windows += prior_on.windows;
        std::printf(
            "%s: obstacles_straight two ways %d, windows %d, flag up %d steps (rule off %d); "
            "t_junction under a prior: two ways %d, windows %d, flag up %d (%d)\n",
            seed_name(seed).c_str(), on.two_ways, on.windows, on.flagged, off.flagged,
            prior_on.two_ways, prior_on.windows, prior_on.flagged, prior_off.flagged);
    }
    EXPECT_GT(windows, 100);      // measured 0, 400 and 146 (own seed, 1, 2)
    EXPECT_GT(prior_windows, 5);  // the rule would have fired under the prior: 8, 11 and 0
}

TEST(ClosedLoop, LoopTenLapsAfterSixtySecondsOfTeaching) {
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("loop", seed, 10);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.laps, 10) << seed_name(seed);
        EXPECT_GE(r.autonomy_pct, 99.0) << seed_name(seed);
        EXPECT_LE(r.mean_abs_offset_m, 0.15 * r.road_width_m) << seed_name(seed);
        EXPECT_EQ(r.offroad_s, 0.0) << seed_name(seed);
        EXPECT_GT(r.lessons, 1000u) << seed_name(seed);
        EXPECT_LT(r.supervision_flag_pct, 5.0) << seed_name(seed);  // it knows this road
    }
}

TEST(ClosedLoop, SuddenDimmingWhileItDrivesKeepsAutonomyAboveNinetyFivePercent) {
    // The scenario dims to 0.55 and 0.45 and brightens to 1.35 at 20, 60, 100, 150 and 200 s
    // after the hand-over, on top of exposure drift and shadow bands.
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("lighting", seed, 10);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.laps, 10) << seed_name(seed);
        EXPECT_GT(r.auto_s, 210.0) << seed_name(seed);  // every event fell in autonomous time
        EXPECT_GE(r.autonomy_pct, 95.0) << seed_name(seed);
        EXPECT_EQ(r.offroad_s, 0.0) << seed_name(seed);
    }
}

TEST(ClosedLoop, AtTheForkTheRoutePriorPicksTheBranch) {
    // The plan (left, right, left, left, right) was shown once each way while teaching.
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("fork", seed, 10);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.fork_passages, 9) << seed_name(seed);
        EXPECT_EQ(r.interventions, 0) << seed_name(seed);  // every passage was the car's own
        EXPECT_EQ(r.fork_correct, r.fork_passages) << seed_name(seed);
        EXPECT_EQ(r.offroad_s, 0.0) << seed_name(seed);  // never between the branches
    }
}

TEST(ClosedLoop, TheNavigatorsPlanNotTheTaughtOneDecidesTheBranch) {
    // Taught with the mixed plan, then told "left" at every fork, and in another run "right":
    // every passage takes the branch it was told, with no rescue by the person (whose own plan
    // could otherwise count as the car's).
    for (const auto& seed : kSeeds)
        for (const std::string branch : {"left", "right"}) {
            const dh::SessionResult r = drive("fork", seed, 10, 0, {branch});
            ASSERT_TRUE(r.error.empty()) << r.error;
            EXPECT_GE(r.fork_passages, 9) << branch << ", " << seed_name(seed);
            EXPECT_EQ(r.interventions, 0) << branch << ", " << seed_name(seed);
            EXPECT_EQ(r.fork_correct, r.fork_passages) << branch << ", " << seed_name(seed);
            EXPECT_EQ(r.offroad_s, 0.0) << branch << ", " << seed_name(seed);
        }
}

TEST(ClosedLoop, WithoutRoutePriorsTheCarTakesABranchButNeverGoesBetweenThem) {
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("fork", seed, 10, 0, {}, false);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.fork_passages, 9) << seed_name(seed);
        EXPECT_EQ(r.offroad_s, 0.0) << seed_name(seed);
        EXPECT_EQ(r.collisions, 0) << seed_name(seed);
        EXPECT_LE(r.interventions, 2) << seed_name(seed);  // 0-2 measured on six seeds
    }
}

TEST(ClosedLoop, ObstaclesAreNeverHitAndTheCarPassesMostOnItsOwn) {
    // Four obstacles a lap. The person watching takes over when the car heads for one; none
    // may be touched, by either driver. Today the person still steps in 2, 9 and 7 times in
    // 10 laps (autonomy 88-97 %, 30-36 of 38-39 passages the car's own; 4, 4 and 11 before the
    // person looked closer while evading, 16 on seed 2 before the throttle forgot more slowly,
    // 13-18 before the steering's divergence was cubed; issue [6] is to bring it to 0):
    // bounded here so it cannot get worse.
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("obstacle", seed, 10);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.obstacle_passages, 36) << seed_name(seed);
        EXPECT_GE(r.obstacle_own_passages, 25) << seed_name(seed);  // most without the person
        EXPECT_EQ(r.collisions, 0) << seed_name(seed);
        EXPECT_EQ(r.offroad_s, 0.0) << seed_name(seed);
        EXPECT_LE(r.interventions, 12) << seed_name(seed);
        EXPECT_GE(r.autonomy_pct, 80.0) << seed_name(seed);
    }
}

TEST(ClosedLoop, PersonFollowingStaysInTheDistanceBandOnItsOwn) {
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("person", seed, 0, 180);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.auto_s, 179.0) << seed_name(seed);
        EXPECT_GE(r.follow_in_band_pct, 90.0) << seed_name(seed);  // the car's own steps only
        EXPECT_LE(r.interventions, 2) << seed_name(seed);
        EXPECT_EQ(r.collisions, 0) << seed_name(seed);
    }
}

// Issue [9]: person following by the person's tracked box (follow.hpp), started on the box where
// the person stands when teaching begins. On every seed the car stays in the band on its own.
// Where the tracker keeps the person the car steers by the box nearly all the time, on the
// person; where it does not, it says it lost them, and the road learner follows on (today the
// shipped seed keeps them for the 180 s; seeds 1 and 2 lose them after about 47 s of following,
// where the person leaves the image at close range in a sharp turn).
TEST(ClosedLoop, PersonFollowingByTheTrackedBoxStaysInTheDistanceBand) {
    int kept = 0;
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("person", seed, 0, 180, {}, true, true);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.auto_s, 179.0) << seed_name(seed);
        EXPECT_GE(r.follow_in_band_pct, 90.0) << seed_name(seed);
        EXPECT_LE(r.interventions, 1) << seed_name(seed);
        EXPECT_EQ(r.collisions, 0) << seed_name(seed);
        if (r.follow_lost_s < 0) {  // kept the person all the way
            ++kept;
            EXPECT_GE(r.follow_box_steered_pct, 85.0) << seed_name(seed);
            EXPECT_GE(r.follow_box_iou_mean, 0.4) << seed_name(seed);  // on the person
        } else {  // lost, after it had followed a while, and not trusted again
            EXPECT_GT(r.follow_lost_s, r.teach_s + 10) << seed_name(seed);
            EXPECT_LT(r.follow_box_steered_pct, 100 * (r.follow_lost_s - r.teach_s) / r.auto_s + 1)
                << seed_name(seed);
        }
    }
    EXPECT_GE(kept, 1);  // of the three seeds (README: the tracker's person-following table)
}

// Issue [6]'s road thresholds on tracks of the suite (boards/host_sim/scenarios/suite), with the
// camera-like renderer and photographed ground: a narrow road, tight bends, and rock among grass
// under changing light (where the fixed match threshold of 0.9 stood the car in failsafe).
TEST(SuiteTracks, RoadsOffTheShippedTracksAreFollowedOnTheirOwn) {
    for (const std::string track : {"suite/narrow", "suite/tight_bends", "suite/lighting_photo"}) {
        for (const auto& seed : kSeeds) {
            const dh::SessionResult r = drive(track, seed, 10);
            ASSERT_TRUE(r.error.empty()) << r.error;
            const std::string what = track + ", " + seed_name(seed);
            EXPECT_GE(r.laps, 10) << what;
            EXPECT_GE(r.autonomy_pct, 99.0) << what;
            EXPECT_LE(r.mean_abs_offset_m, 0.15 * r.road_width_m) << what;
            EXPECT_EQ(r.offroad_s, 0.0) << what;
            // The flag is up at most 10 % of the time the car drove itself on a road it knows
            // (measured 0-8.5 %, lighting_photo's light changes included; before the features
            // left a code's far tail out, lighting_photo's seed 1 had it up 10.8 %).
            EXPECT_LE(r.supervision_flag_pct, 10.0) << what;
        }
    }
}

// Issue [6]'s split and merge thresholds where each way loops back and joins the trunk from the
// side, a few metres before the next split: the commanded branch every time, never between the
// branches, no intervention at the merges (before the navigator named the car's own side there,
// the person took over at 6-8 of them per 10 laps), and the flag rarely up.
TEST(SuiteTracks, SplitsThatMergeBackAreDrivenWithoutThePerson) {
    for (const std::string track : {"suite/t_junction", "suite/merge"}) {
        for (const auto& seed : kSeeds) {
            const dh::SessionResult r = drive(track, seed, 10);
            ASSERT_TRUE(r.error.empty()) << r.error;
            const std::string what = track + ", " + seed_name(seed);
            EXPECT_GE(r.laps, 10) << what;
            EXPECT_GE(r.fork_passages, 9) << what;
            EXPECT_EQ(r.fork_correct, r.fork_passages) << what;
            EXPECT_EQ(r.interventions, 0) << what;
            EXPECT_EQ(r.offroad_s, 0.0) << what;
            EXPECT_EQ(r.collisions, 0) << what;
            // Up at most 10 % of the time the car drove itself (measured 1.5-8 %; 10-16 % on merge
            // while the plain vote's coherence under a route prior was judged as well).
            EXPECT_LE(r.supervision_flag_pct, 10.0) << what;
        }
    }
}

// Issue [6]'s person threshold off the shipped track: a person on photographed grass who turns
// by 90-135 degrees. In band at least 95 % of the car's own steps (measured 97.9-98.3 %; 86-96 %
// while the throttle forgot as fast as the steering, and the car took the corners too fast).
TEST(SuiteTracks, APersonTurningSharplyOnGrassIsFollowedInTheBand) {
    for (const auto& seed : kSeeds) {
        const dh::SessionResult r = drive("suite/person_grass", seed, 0, 180);
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.follow_in_band_pct, 95.0) << seed_name(seed);
        EXPECT_EQ(r.collisions, 0) << seed_name(seed);
        // "In band" counts the car's own steps; the person still takes over at the sharpest
        // corners (6 times on each seed, 5-7 before): bounded so it cannot get worse.
        EXPECT_LE(r.interventions, 7) << seed_name(seed);
    }
}

}  // namespace
}  // namespace solar::drive::test
