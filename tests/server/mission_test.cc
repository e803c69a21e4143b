#include "server/runtime/mission.h"

#include <gtest/gtest.h>

namespace magnav::runtime {
namespace {

using M = Mission;

TEST(Mission, RunLifecycle) {
  MissionStateMachine m;
  EXPECT_EQ(m.state(), M::kIdle);
  EXPECT_FALSE(m.start_run());
  EXPECT_EQ(m.state(), M::kRepeating);
  m.obstacle(true);
  EXPECT_EQ(m.state(), M::kObstacleStop);
  m.obstacle(false);
  EXPECT_EQ(m.state(), M::kRepeating);
  EXPECT_FALSE(m.pause());
  EXPECT_EQ(m.state(), M::kPaused);
  m.obstacle(true);  // ignored while paused
  EXPECT_EQ(m.state(), M::kPaused);
  EXPECT_TRUE(m.pause());
  EXPECT_FALSE(m.resume());
  m.finish_run(true);
  EXPECT_EQ(m.state(), M::kDone);
  EXPECT_FALSE(m.run_active());
  EXPECT_FALSE(m.start_run());  // done -> a new run
  m.finish_run(false);
  EXPECT_EQ(m.state(), M::kFailed);
}

TEST(Mission, RefusalsNameTheState) {
  MissionStateMachine m;
  auto err = m.pause();
  ASSERT_TRUE(err);
  EXPECT_NE(err->find("idle"), std::string::npos);
  EXPECT_TRUE(m.resume());
  EXPECT_TRUE(m.stop());
  EXPECT_TRUE(m.finish_teach());
  EXPECT_FALSE(m.start_teach());
  EXPECT_TRUE(m.start_run());
  EXPECT_TRUE(m.start_teach());
  EXPECT_FALSE(m.finish_teach());
  EXPECT_EQ(m.state(), M::kIdle);
}

// E-stop wins from every state and only release leaves it.
TEST(Mission, EstopWinsFromAnyStateAndOnlyReleaseLeaves) {
  for (int start = 0; start < 8; ++start) {
    MissionStateMachine m;
    switch (static_cast<M>(start)) {
      case M::kIdle: break;
      case M::kTeaching: (void)m.start_teach(); break;
      case M::kRepeating: (void)m.start_run(); break;
      case M::kPaused: (void)m.start_run(); (void)m.pause(); break;
      case M::kObstacleStop: (void)m.start_run(); m.obstacle(true); break;
      case M::kEstopped: m.estop(); break;
      case M::kDone: (void)m.start_run(); m.finish_run(true); break;
      case M::kFailed: (void)m.start_run(); m.finish_run(false); break;
    }
    ASSERT_EQ(m.state(), static_cast<M>(start));
    m.estop();
    EXPECT_EQ(m.state(), M::kEstopped);
    EXPECT_FALSE(m.robot_may_move());
    // Nothing else leaves it.
    EXPECT_TRUE(m.start_run());
    EXPECT_TRUE(m.start_teach());
    EXPECT_TRUE(m.resume());
    EXPECT_TRUE(m.pause());
    EXPECT_TRUE(m.stop());
    m.obstacle(false);
    m.obstacle(true);
    m.finish_run(true);
    m.estop();
    EXPECT_EQ(m.state(), M::kEstopped);
    EXPECT_TRUE(m.release(M::kRepeating));
    const bool had_run = start == 2 || start == 3 || start == 4;
    if (had_run) {
      EXPECT_FALSE(m.release(M::kPaused));
      EXPECT_EQ(m.state(), M::kPaused);
    } else {
      EXPECT_TRUE(m.release(M::kPaused));
      EXPECT_FALSE(m.release(M::kIdle));
      EXPECT_EQ(m.state(), M::kIdle);
    }
  }
}

TEST(Mission, ReleaseToIdleEndsTheRun) {
  MissionStateMachine m;
  (void)m.start_run();
  m.estop();
  EXPECT_TRUE(m.run_active());
  EXPECT_FALSE(m.release(M::kIdle));
  EXPECT_FALSE(m.run_active());
  EXPECT_EQ(m.state(), M::kIdle);
}

TEST(Mission, Names) {
  EXPECT_EQ(to_string(M::kObstacleStop), "obstacle_stop");
  EXPECT_EQ(to_string(M::kEstopped), "estopped");
}

}  // namespace
}  // namespace magnav::runtime
