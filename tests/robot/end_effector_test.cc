#include "robot/end_effector.h"

#include <gtest/gtest.h>

#include "tests/support/test_data.h"

namespace anthesis::robot {
namespace {

RigProfile Rig(const std::string& name) {
  auto rig = LoadRigProfile(testing::SourceDir() / "resources" / "rigs" / (name + ".yaml"));
  EXPECT_TRUE(rig.ok());
  return *rig;
}

TEST(EndEffector, SprayPulseUsesTheProfilesTiming) {
  auto nozzle = EndEffector::Create(*Rig("pollinator").end_effector);
  ASSERT_TRUE(nozzle.ok()) << nozzle.error().ToString();
  auto pulse = nozzle->ActionLines("spray_pulse");
  ASSERT_TRUE(pulse.ok());
  EXPECT_EQ(*pulse, (std::vector<std::string>{"M8", "G4P0.25", "M9"}));
  EXPECT_DOUBLE_EQ(EndEffector::DwellSeconds(*pulse), 0.25);
  auto longer = nozzle->ActionLines("spray_pulse", {{"pulse_s", 0.6}});
  ASSERT_TRUE(longer.ok());
  EXPECT_EQ((*longer)[1], "G4P0.6");
  EXPECT_FALSE(EndEffector::After(*pulse).flood);  // the valve ends closed
  EXPECT_TRUE(EndEffector::After(*nozzle->ActionLines("valve_on")).flood);
  EXPECT_FALSE(nozzle->ActionLines("spray_pulse", {{"pulse_s", -1.0}}).ok());
  EXPECT_FALSE(nozzle->ActionLines("spray_pulse", {{"pulse", 1.0}}).ok());
  EXPECT_EQ(nozzle->ActionLines("dance").error().code, ErrorCode::kNotFound);
}

TEST(EndEffector, PickingHeadSequencesFollowPaperH) {
  auto head = EndEffector::Create(*Rig("harvester").end_effector);
  ASSERT_TRUE(head.ok()) << head.error().ToString();
  auto grip = head->SequenceLines("grip");
  ASSERT_TRUE(grip.ok());
  // close claws, open, extend the cylinder, suck, close claws around the flower
  const AccessoryState after_grip = EndEffector::After(*grip);
  EXPECT_EQ(after_grip.spindle, 3);   // claws closed
  EXPECT_TRUE(after_grip.mist);       // suction on
  EXPECT_TRUE(after_grip.flood);      // cylinder extended
  EXPECT_NEAR(EndEffector::DwellSeconds(*grip), 0.4 + 0.4 + 0.3 + 0.5 + 0.4, 1e-9);
  auto release = head->SequenceLines("release");
  ASSERT_TRUE(release.ok());
  const AccessoryState after_release = EndEffector::After(*release, after_grip);
  EXPECT_EQ(after_release.spindle, 5);
  EXPECT_FALSE(after_release.mist);   // M9 clears suction and the cylinder together
  EXPECT_FALSE(after_release.flood);
}

TEST(EndEffector, RefusesActionsThatMove) {
  EndEffectorProfile p = *Rig("pollinator").end_effector;
  p.actions["sneaky"] = {"M8", "G0 X10"};
  auto e = EndEffector::Create(p);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("sneaky"), std::string::npos);
  p.actions.erase("sneaky");
  p.actions["bad"] = {"G4"};
  EXPECT_FALSE(EndEffector::Create(p).ok());
  p.actions.erase("bad");
  p.actions["aux"] = {"M64 P2", "G4 P0.1", "M65 P2"};  // grblHAL digital outputs are fine
  auto with_aux = EndEffector::Create(p);
  ASSERT_TRUE(with_aux.ok()) << with_aux.error().ToString();
  EXPECT_EQ(EndEffector::After({"M64P2"}).aux, 4u);
}

}  // namespace
}  // namespace anthesis::robot
