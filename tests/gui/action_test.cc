#include "gui/app/action.h"

#include <gtest/gtest.h>

namespace anthesis::gui {
namespace {

TEST(Actions, PositionalAndNamedArgumentsFillTheStruct) {
  auto a = MakeAction("show_panel", {{"log"}, {{"visible", "false"}}});
  ASSERT_TRUE(a.ok()) << a.error().message;
  const auto& show = std::get<actions::ShowPanel>(*a);
  EXPECT_EQ(show.panel, "log");
  EXPECT_FALSE(show.visible);

  auto orbit = MakeAction("orbit_view", {{}, {{"zoom", "1.5"}, {"azimuth", "-30"}}});
  ASSERT_TRUE(orbit.ok());
  EXPECT_DOUBLE_EQ(std::get<actions::OrbitView>(*orbit).zoom, 1.5);
  EXPECT_DOUBLE_EQ(std::get<actions::OrbitView>(*orbit).azimuth_deg, -30.0);
  EXPECT_DOUBLE_EQ(std::get<actions::OrbitView>(*orbit).elevation_deg, 0.0);
}

TEST(Actions, ErrorsNameTheProblem) {
  auto unknown = MakeAction("show_panle", {});
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().message.find("did you mean 'show_panel'"), std::string::npos)
      << unknown.error().message;
  auto missing = MakeAction("select_flower", {});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("missing required parameter 'id'"), std::string::npos);
  auto typed = MakeAction("select_flower", {{"three"}, {}});
  ASSERT_FALSE(typed.ok());
  EXPECT_NE(typed.error().message.find("integer"), std::string::npos);
  auto extra = MakeAction("quit", {{"now"}, {}});
  EXPECT_FALSE(extra.ok());
  auto bad_key = MakeAction("orbit_view", {{}, {{"zoomm", "2"}}});
  ASSERT_FALSE(bad_key.ok());
  EXPECT_NE(bad_key.error().message.find("zoom"), std::string::npos);
  auto twice = MakeAction("select_flower", {{"1"}, {{"id", "2"}}});
  EXPECT_FALSE(twice.ok());
  auto inf = MakeAction("orbit_view", {{"inf"}, {}});
  EXPECT_FALSE(inf.ok());
}

TEST(Actions, CatalogueListsEveryActionWithItsParameters) {
  const auto catalogue = ActionCatalogue();
  ASSERT_EQ(catalogue.size(), std::variant_size_v<Action>);
  bool found = false;
  for (const auto& info : catalogue) {
    EXPECT_FALSE(info.help.empty()) << info.name;
    if (info.name == "set") {
      found = true;
      ASSERT_EQ(info.params.size(), 2u);
      EXPECT_EQ(info.params[0].name, "key");
      EXPECT_TRUE(info.params[0].required);
    }
  }
  EXPECT_TRUE(found);
}

TEST(Actions, JsonNamesTheActionAndItsFields) {
  const nlohmann::json j = ActionToJson(actions::SetSetting{"camera.show_ids", "false"});
  EXPECT_EQ(j["action"], "set");
  EXPECT_EQ(j["key"], "camera.show_ids");
  EXPECT_EQ(ActionName(actions::Quit{}), "quit");
}

}  // namespace
}  // namespace anthesis::gui
