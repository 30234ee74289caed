// Drive modes and safety: boot disarmed, arming, teach, auto, override at once, failsafe causes
// within 100 ms, re-arming only through "disarmed".
#include <gtest/gtest.h>

#include <drive/modes.hpp>
#include <functional>

namespace solar::drive {
namespace {

constexpr hal::StampNs kMs = hal::kNsPerMs;

// A healthy world at time t: fresh frame, valid RC, sticks centred.
Inputs healthy(hal::StampNs t, SwitchPosition sw) {
    Inputs in;
    in.now_ns = t;
    in.mode_switch = sw;
    in.rc_valid = true;
    in.rc_stamp_ns = t;
    in.frame_stamp_ns = t;
    in.last_step_ns = 5 * kMs;
    return in;
}

// Steps every 10 ms from t until the mode is `want` or `limit` passes; returns the time taken.
hal::StampNs time_to(ModeMachine& m, Mode want, hal::StampNs t, hal::StampNs limit,
                     const std::function<Inputs(hal::StampNs)>& inputs) {
    for (hal::StampNs dt = 0; dt <= limit; dt += 10 * kMs)
        if (m.step(inputs(t + dt)) == want) return dt;
    return -1;
}

TEST(DriveModes, BootsDisarmedAndArmsOnlyAfterTheSwitchWasAtDisarmed) {
    ModeMachine m;
    EXPECT_EQ(m.mode(), Mode::kDisarmed);
    // Switch already at "auto" when the car boots: it must not drive.
    EXPECT_EQ(m.step(healthy(0, SwitchPosition::kHigh)), Mode::kDisarmed);
    EXPECT_EQ(m.step(healthy(10 * kMs, SwitchPosition::kHigh)), Mode::kDisarmed);
    EXPECT_EQ(m.step(healthy(20 * kMs, SwitchPosition::kLow)), Mode::kDisarmed);
    EXPECT_EQ(m.step(healthy(30 * kMs, SwitchPosition::kMiddle)), Mode::kTeach);
    EXPECT_EQ(m.step(healthy(40 * kMs, SwitchPosition::kHigh)), Mode::kAutoFull);
    EXPECT_TRUE(m.authority(healthy(40 * kMs, SwitchPosition::kHigh)).learner_throttles);
    EXPECT_EQ(m.step(healthy(50 * kMs, SwitchPosition::kLow)), Mode::kDisarmed);
    EXPECT_TRUE(m.authority(healthy(50 * kMs, SwitchPosition::kLow)).neutral);
}

TEST(DriveModes, TeachLearnsOnlyWhileThePersonDrivesForward) {
    ModeMachine m;
    m.step(healthy(0, SwitchPosition::kLow));
    m.step(healthy(10 * kMs, SwitchPosition::kMiddle));
    Inputs in = healthy(20 * kMs, SwitchPosition::kMiddle);
    in.stick_throttle = 0.0;
    m.step(in);
    EXPECT_FALSE(m.authority(in).lesson);
    in.stick_throttle = 0.4;
    m.step(in);
    const Authority a = m.authority(in);
    EXPECT_TRUE(a.lesson);
    EXPECT_TRUE(a.person_steers);
    EXPECT_FALSE(a.learner_steers);
}

TEST(DriveModes, StickInputOverridesOnTheSameStepAndHandsBackWhenReleased) {
    ModeMachine m;
    m.step(healthy(0, SwitchPosition::kLow));
    can::Command steer_only;
    steer_only.mode = can::ModeRequest::kAutoSteer;
    Inputs c = healthy(10 * kMs, SwitchPosition::kLow);
    c.command = steer_only;
    m.step(c);  // choose the flavour while disarmed
    EXPECT_EQ(m.step(healthy(20 * kMs, SwitchPosition::kHigh)), Mode::kAutoSteer);
    Inputs grab = healthy(30 * kMs, SwitchPosition::kHigh);
    grab.stick_steer = 0.3;
    EXPECT_EQ(m.step(grab), Mode::kOverride);
    EXPECT_TRUE(m.authority(grab).lesson);  // an override is a lesson
    EXPECT_TRUE(m.authority(grab).person_steers);
    // Released: back to auto after 300 ms of centred sticks, not before.
    EXPECT_EQ(m.step(healthy(40 * kMs, SwitchPosition::kHigh)), Mode::kOverride);
    EXPECT_EQ(m.step(healthy(330 * kMs, SwitchPosition::kHigh)), Mode::kOverride);
    EXPECT_EQ(m.step(healthy(340 * kMs, SwitchPosition::kHigh)), Mode::kAutoSteer);
    // In auto-steer the person keeps the throttle; throttle alone is not an override.
    Inputs gas = healthy(350 * kMs, SwitchPosition::kHigh);
    gas.stick_throttle = 0.5;
    EXPECT_EQ(m.step(gas), Mode::kAutoSteer);
    EXPECT_TRUE(m.authority(gas).person_throttles);
}

class FailsafeTest : public ::testing::TestWithParam<int> {};

TEST_P(FailsafeTest, EachCauseReachesFailsafeOnTheFirstStepItIsDetectable) {
    SafetyConfig cfg;
    cfg.heartbeat_timeout_ns = 300 * kMs;
    cfg.heartbeat_required = true;  // a car that must not drive without its host
    ModeMachine m(cfg);
    hal::StampNs t = 0;
    m.step(healthy(t, SwitchPosition::kLow));
    Inputs arm = healthy(t += 10 * kMs, SwitchPosition::kHigh);
    arm.heartbeat_ns = t;
    ASSERT_EQ(m.step(arm), Mode::kAutoFull);
    const hal::StampNs fault_at = t + 10 * kMs;
    const int cause = GetParam();
    // The fault happens at fault_at; the machine must act on the first step (every 10 ms
    // here) at which it is detectable.
    hal::StampNs detectable = fault_at;
    auto world = [&](hal::StampNs now) {
        Inputs in = healthy(now, SwitchPosition::kHigh);
        in.heartbeat_ns = now;
        switch (cause) {
            case 1:  // camera stops: frames stay at fault_at
                in.frame_stamp_ns = std::min(now, fault_at);
                break;
            case 2:  // RC signal lost
                in.rc_valid = now < fault_at;
                break;
            case 3:  // heartbeat stops
                if (now >= fault_at) in.heartbeat_ns.reset();
                break;
            case 4:  // one loop step overran
                if (now >= fault_at) in.last_step_ns = 80 * kMs;
                break;
            case 5:  // a servo write failed
                in.servo_fault = now >= fault_at;
                break;
            case 6:  // the learner stops recognising the view
                in.lost_for_ns = now >= fault_at ? now - fault_at : 0;
                break;
            case 7:  // the clock steps back by half a second
                if (now >= fault_at)
                    in.now_ns = in.rc_stamp_ns = in.frame_stamp_ns = now - 500 * kMs;
                if (now >= fault_at) in.heartbeat_ns = in.now_ns;
                break;
        }
        return in;
    };
    if (cause == 1) detectable = fault_at + cfg.camera_timeout_ns;
    if (cause == 3) detectable = fault_at + cfg.heartbeat_timeout_ns;
    if (cause == 6) detectable = fault_at + cfg.lost_timeout_ns;
    const hal::StampNs took = time_to(m, Mode::kFailsafe, fault_at, 2000 * kMs, world);
    ASSERT_GE(took, 0) << "never reached failsafe, cause " << cause;
    EXPECT_GE(fault_at + took, detectable) << "cause " << cause << ": not before its time";
    EXPECT_LE(fault_at + took - detectable, 10 * kMs) << "cause " << cause;
    EXPECT_EQ(static_cast<int>(m.cause()), cause);
    EXPECT_TRUE(m.authority(world(fault_at + took)).neutral);
    EXPECT_FALSE(m.armed());
}

INSTANTIATE_TEST_SUITE_P(Causes, FailsafeTest, ::testing::Values(1, 2, 3, 4, 5, 6, 7));

TEST(DriveModes, AfterAFailsafeTheCarStaysNeutralUntilDisarmedAndRearmed) {
    ModeMachine m;
    m.step(healthy(0, SwitchPosition::kLow));
    m.step(healthy(10 * kMs, SwitchPosition::kHigh));
    Inputs lost = healthy(20 * kMs, SwitchPosition::kHigh);
    lost.rc_valid = false;
    EXPECT_EQ(m.step(lost), Mode::kFailsafe);
    // Signal back, switch still at auto: stays in failsafe (neutral).
    EXPECT_EQ(m.step(healthy(30 * kMs, SwitchPosition::kHigh)), Mode::kFailsafe);
    EXPECT_EQ(m.step(healthy(40 * kMs, SwitchPosition::kLow)), Mode::kDisarmed);
    EXPECT_EQ(m.step(healthy(50 * kMs, SwitchPosition::kHigh)), Mode::kAutoFull);
}

// ---- the switch is a level; CAN acts only inside what it allows -------------------------

Inputs with_command(Inputs in, can::Command c, bool heartbeat = true) {
    in.command = c;
    if (heartbeat) in.heartbeat_ns = in.now_ns;
    return in;
}
const can::Command kArmAuto{can::ArmRequest::kArm, can::ModeRequest::kAutoFull};

TEST(DriveModes, ASwitchMovedDuringAFailsafeDoesNotArmWhenItClears) {
    ModeMachine m;
    m.step(healthy(0, SwitchPosition::kLow));
    for (hal::StampNs t = 10 * kMs; t < 50 * kMs; t += 10 * kMs) {
        Inputs lost = healthy(t, SwitchPosition::kHigh);
        lost.rc_valid = false;  // a fault while disarmed, the switch moved meanwhile
        EXPECT_EQ(m.step(lost), Mode::kDisarmed);
    }
    EXPECT_EQ(m.step(healthy(50 * kMs, SwitchPosition::kHigh)), Mode::kDisarmed);
    EXPECT_EQ(m.step(healthy(60 * kMs, SwitchPosition::kLow)), Mode::kDisarmed);
    EXPECT_EQ(m.step(healthy(70 * kMs, SwitchPosition::kHigh)), Mode::kAutoFull);
}

TEST(DriveModes, SwitchLowIsDisarmedWhateverCanSays) {
    ModeMachine m;
    for (int i = 0; i < 10; ++i) {
        const Inputs in = with_command(healthy(i * 10 * kMs, SwitchPosition::kLow), kArmAuto);
        EXPECT_EQ(m.step(in), Mode::kDisarmed) << i;
        EXPECT_TRUE(m.authority(in).neutral);
    }
}

TEST(DriveModes, FlippingTheSwitchLowDisarmsWhileTheHostKeepsArming) {
    ModeMachine m;
    m.step(healthy(0, SwitchPosition::kLow));
    ASSERT_EQ(m.step(with_command(healthy(10 * kMs, SwitchPosition::kHigh), kArmAuto)),
              Mode::kAutoFull);
    for (int i = 2; i < 12; ++i)
        EXPECT_EQ(m.step(with_command(healthy(i * 10 * kMs, SwitchPosition::kLow), kArmAuto)),
                  Mode::kDisarmed)
            << "step " << i;
}

TEST(DriveModes, BootingWithTheSwitchHighACanArmDoesNotDrive) {
    ModeMachine m;
    for (int i = 0; i < 10; ++i)
        EXPECT_EQ(m.step(with_command(healthy(i * 10 * kMs, SwitchPosition::kHigh), kArmAuto)),
                  Mode::kDisarmed)
            << "step " << i;
}

TEST(DriveModes, ACanAutoRequestDoesNotSkipTheHandBack) {
    ModeMachine m;
    m.step(healthy(0, SwitchPosition::kLow));
    ASSERT_EQ(m.step(healthy(10 * kMs, SwitchPosition::kHigh)), Mode::kAutoFull);
    Inputs grab = healthy(20 * kMs, SwitchPosition::kHigh);
    grab.stick_steer = 0.5;
    ASSERT_EQ(m.step(grab), Mode::kOverride);
    // Sticks released; the host asks for auto at once, every step.
    for (hal::StampNs t = 30 * kMs; t < 320 * kMs; t += 10 * kMs)
        EXPECT_EQ(m.step(with_command(healthy(t, SwitchPosition::kHigh), kArmAuto)),
                  Mode::kOverride)
            << t / kMs << " ms";
    EXPECT_EQ(m.step(healthy(330 * kMs, SwitchPosition::kHigh)), Mode::kAutoFull);
}

TEST(DriveModes, ACanDisarmHoldsUntilTheHostArmsWithHeartbeatsOrTheSwitchGoesLow) {
    ModeMachine m;
    hal::StampNs t = 0;
    auto at = [&](SwitchPosition sw) { return healthy(t += 10 * kMs, sw); };
    m.step(at(SwitchPosition::kLow));
    ASSERT_EQ(m.step(at(SwitchPosition::kMiddle)), Mode::kTeach);
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kMiddle), {can::ArmRequest::kDisarm}, false)),
              Mode::kDisarmed);
    EXPECT_EQ(m.step(at(SwitchPosition::kMiddle)), Mode::kDisarmed);  // the disarm holds
    // A CAN arm without heartbeats is refused; with them the car is back in the switch's mode.
    const can::Command arm{can::ArmRequest::kArm};
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kMiddle), arm, false)), Mode::kDisarmed);
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kMiddle), arm, true)), Mode::kTeach);
    // The host chooses the auto flavour; the switch chooses auto.
    can::Command steer_only;
    steer_only.mode = can::ModeRequest::kAutoSteer;
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kMiddle), steer_only)), Mode::kTeach);
    EXPECT_EQ(m.step(at(SwitchPosition::kHigh)), Mode::kAutoSteer);
    // Disarmed by CAN, re-armed by the switch through "disarmed".
    m.step(with_command(at(SwitchPosition::kHigh), {can::ArmRequest::kDisarm}));
    EXPECT_EQ(m.step(at(SwitchPosition::kHigh)), Mode::kDisarmed);
    EXPECT_EQ(m.step(at(SwitchPosition::kLow)), Mode::kDisarmed);
    EXPECT_EQ(m.step(at(SwitchPosition::kMiddle)), Mode::kTeach);
}

TEST(DriveModes, TheHostCannotHandTheLearnerTheThrottleMidDrive) {
    ModeMachine m;
    hal::StampNs t = 0;
    auto at = [&](SwitchPosition sw) { return healthy(t += 10 * kMs, sw); };
    can::Command steer_only, full;
    steer_only.mode = can::ModeRequest::kAutoSteer;
    full.mode = can::ModeRequest::kAutoFull;
    m.step(with_command(at(SwitchPosition::kLow), steer_only));
    ASSERT_EQ(m.step(at(SwitchPosition::kHigh)), Mode::kAutoSteer);
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh), full)), Mode::kAutoSteer);
    can::Command teach;
    teach.mode = can::ModeRequest::kTeach;  // teach or auto is the switch's to say
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh), teach)), Mode::kAutoSteer);
    // Nor by stopping the car and letting it go again with another flavour.
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh), {can::ArmRequest::kDisarm})),
              Mode::kDisarmed);
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh),
                                  {can::ArmRequest::kArm, can::ModeRequest::kAutoFull})),
              Mode::kAutoSteer);
    Inputs grab = at(SwitchPosition::kHigh);
    grab.stick_steer = 0.5;
    ASSERT_EQ(m.step(grab), Mode::kOverride);
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh), full)), Mode::kOverride);
    t += 200 * kMs;  // sticks centred, not yet 300 ms; the host still alive
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh), {})), Mode::kOverride);
    t += 200 * kMs;
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kHigh), {})),
              Mode::kAutoSteer);  // the flavour it had
    // While it teaches (not driving itself), the host may choose.
    ASSERT_EQ(m.step(at(SwitchPosition::kMiddle)), Mode::kTeach);
    EXPECT_EQ(m.step(with_command(at(SwitchPosition::kMiddle), full)), Mode::kTeach);
    EXPECT_EQ(m.step(at(SwitchPosition::kHigh)), Mode::kAutoFull);
}

TEST(DriveModes, ACarArmedOverCanFailsafesWhenTheHeartbeatsStop) {
    SafetyConfig cfg;
    ModeMachine m(cfg);
    hal::StampNs t = 0;
    m.step(healthy(t, SwitchPosition::kLow));
    m.step(healthy(t += 10 * kMs, SwitchPosition::kHigh));
    m.step(with_command(healthy(t += 10 * kMs, SwitchPosition::kHigh), {can::ArmRequest::kDisarm}));
    ASSERT_EQ(m.step(with_command(healthy(t += 10 * kMs, SwitchPosition::kHigh),
                                  {can::ArmRequest::kArm})),
              Mode::kAutoFull);
    const hal::StampNs last_heartbeat = t;
    const hal::StampNs took =
        time_to(m, Mode::kFailsafe, t + 10 * kMs, 2000 * kMs,
                [](hal::StampNs now) { return healthy(now, SwitchPosition::kHigh); });
    ASSERT_GE(took, 0) << "a host that armed the car and went silent kept it driving";
    EXPECT_LE(t + 10 * kMs + took - last_heartbeat, cfg.heartbeat_timeout_ns + 100 * kMs);
    EXPECT_EQ(m.cause(), FailsafeCause::kHeartbeatLost);
    // A car armed by the switch alone needs no host.
    ModeMachine rc_only(cfg);
    rc_only.step(healthy(0, SwitchPosition::kLow));
    EXPECT_EQ(time_to(rc_only, Mode::kFailsafe, 10 * kMs, 2000 * kMs,
                      [](hal::StampNs now) { return healthy(now, SwitchPosition::kHigh); }),
              -1);
}

}  // namespace
}  // namespace solar::drive
