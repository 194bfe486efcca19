#include "gui/app/settings.h"

#include <fstream>

#include <gtest/gtest.h>

#include "gui/app/persistence.h"
#include "tests/support/test_data.h"

namespace anthesis::gui {
namespace {

TEST(Settings, SetAndGetEveryKindByKey) {
  Settings s;
  ASSERT_TRUE(SetSetting(s, "camera.show_mask", "false").ok());
  EXPECT_FALSE(s.show_mask);
  ASSERT_TRUE(SetSetting(s, "machine.jog_step_mm", " 2.5 ").ok());
  EXPECT_DOUBLE_EQ(s.jog_step_mm, 2.5);
  ASSERT_TRUE(SetSetting(s, "calibration.model", "fisheye").ok());
  EXPECT_EQ(s.calib_model, "fisheye");
  EXPECT_EQ(*GetSetting(s, "camera.show_mask"), "false");
  EXPECT_EQ(*GetSetting(s, "machine.jog_step_mm"), "2.5");
}

TEST(Settings, RejectsBadValuesWithTheKeyInTheMessage) {
  Settings s;
  const Status bad_bool = SetSetting(s, "camera.show_mask", "maybe");
  ASSERT_FALSE(bad_bool.ok());
  EXPECT_NE(bad_bool.error().message.find("camera.show_mask"), std::string::npos);
  EXPECT_TRUE(s.show_mask) << "a rejected value must not change the setting";
  EXPECT_FALSE(SetSetting(s, "machine.jog_step_mm", "nan").ok());
  EXPECT_FALSE(SetSetting(s, "machine.jog_step_mm", "1e9").ok());
  EXPECT_FALSE(SetSetting(s, "machine.jog_step_mm", "3mm").ok());
  EXPECT_FALSE(SetSetting(s, "calibration.model", "pinhole6").ok());
  const Status unknown = SetSetting(s, "no.such", "1");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
}

TEST(Settings, EveryFieldRoundTripsThroughText) {
  Settings a;
  a.show_scores = true;
  a.jog_feed_mm_min = 777.25;
  a.camera_source = "folder:/tmp/x y";
  Settings b;
  for (const auto& field : SettingFields()) {
    ASSERT_TRUE(SetSetting(b, field.key, *GetSetting(a, field.key)).ok()) << field.key;
  }
  EXPECT_EQ(SettingsToJson(a), SettingsToJson(b));
}

TEST(Ini, ParsesSectionsCommentsAndReportsMalformedLines) {
  const auto dir = testing::MakeTempDir("ini");
  {
    std::ofstream out(dir / "a.ini");
    out << "# comment\n[settings]\ncamera.show_mask = false\n\n[layout]\nleft_fraction=0.4\n";
  }
  auto ini = ReadIni(dir / "a.ini");
  ASSERT_TRUE(ini.ok()) << ini.error().message;
  EXPECT_EQ(ini->sections["settings"]["camera.show_mask"], "false");
  EXPECT_EQ(ini->sections["layout"]["left_fraction"], "0.4");
  {
    std::ofstream out(dir / "b.ini");
    out << "[settings\nx = 1\n";
  }
  auto bad = ReadIni(dir / "b.ini");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find(":1:"), std::string::npos) << bad.error().message;
  EXPECT_FALSE(ReadIni(dir / "missing.ini").ok());
}

TEST(Persistence, StateSurvivesASaveAndLoadAndBadEntriesBecomeWarnings) {
  const auto dir = testing::MakeTempDir("persist");
  const std::vector<PanelInfo> panels = {{"scene", "3D Scene", DockArea::kRight, true},
                                         {"log", "Log", DockArea::kBottomRight, true}};
  AppState saved;
  ResetLayoutState(saved, panels);
  saved.settings.show_ids = false;
  saved.panels["log"].area = DockArea::kBottomLeft;
  saved.panels["scene"].visible = false;
  saved.layout.left_fraction = 0.35;
  WindowPlacement placement;
  placement.width = 1111;
  ASSERT_TRUE(SaveStationIni(dir, saved, placement).ok());

  AppState loaded;
  ResetLayoutState(loaded, panels);
  const auto warnings = LoadStationIni(dir, panels, loaded);
  EXPECT_TRUE(warnings.empty());
  EXPECT_FALSE(loaded.settings.show_ids);
  EXPECT_EQ(loaded.panels["log"].area, DockArea::kBottomLeft);
  EXPECT_FALSE(loaded.panels["scene"].visible);
  EXPECT_DOUBLE_EQ(loaded.layout.left_fraction, 0.35);
  EXPECT_EQ(LoadWindowPlacement(dir).width, 1111);

  {
    std::ofstream out(StationIniPath(dir), std::ios::app);
    out << "\n[settings]\ncamera.show_ids = perhaps\n[layout]\nleft_fraction = 7\n[window]\nwidth = 5\n";
  }
  AppState again;
  ResetLayoutState(again, panels);
  const auto more = LoadStationIni(dir, panels, again);
  EXPECT_EQ(more.size(), 3u);
  EXPECT_TRUE(again.settings.show_ids) << "a bad value falls back to the default";
  EXPECT_EQ(LoadWindowPlacement(dir).width, WindowPlacement{}.width);
}

}  // namespace
}  // namespace anthesis::gui
