#include "gui/script/script.h"

#include <gtest/gtest.h>

#include "gui/script/condition.h"

namespace anthesis::gui {
namespace {

TEST(ScriptTokens, QuotesCommentsAndEscapes) {
  auto t = TokenizeScriptLine(R"(set key=camera.source value="folder:/a b/c" # trailing)");
  ASSERT_TRUE(t.ok());
  ASSERT_EQ(t->size(), 3u);
  EXPECT_EQ((*t)[2], "value=folder:/a b/c");
  auto escaped = TokenizeScriptLine(R"(x "a\"b")");
  ASSERT_TRUE(escaped.ok());
  EXPECT_EQ((*escaped)[1], "a\"b");
  EXPECT_FALSE(TokenizeScriptLine(R"(x "open)").ok());
  EXPECT_TRUE(TokenizeScriptLine("   # only a comment")->empty());
}

TEST(Script, ParsesEveryKindOfStep) {
  const std::string text =
      "# a script\n"
      "show_panel log\n"
      "try set camera.show_mask maybe\n"
      "wait_until frame.count >= 3 timeout=2.5\n"
      "expect settings.camera.show_mask == true\n"
      "wait_frames 4\n"
      "wait_seconds 0.1\n"
      "screenshot final-view\n";
  auto script = ParseScript(text, "t.script");
  ASSERT_TRUE(script.ok()) << script.error().message;
  ASSERT_EQ(script->steps.size(), 7u);
  EXPECT_EQ(script->steps[0].kind, ScriptStep::Kind::kAction);
  EXPECT_EQ(script->steps[0].line, 2);
  EXPECT_TRUE(script->steps[1].tolerate_failure);
  EXPECT_EQ(script->steps[2].kind, ScriptStep::Kind::kWaitUntil);
  EXPECT_DOUBLE_EQ(script->steps[2].timeout_s, 2.5);
  EXPECT_EQ(script->steps[2].condition.op, CompareOp::kGreaterEqual);
  EXPECT_EQ(script->steps[3].kind, ScriptStep::Kind::kExpect);
  EXPECT_EQ(script->steps[4].frames, 4);
  EXPECT_DOUBLE_EQ(script->steps[5].seconds, 0.1);
  EXPECT_EQ(script->steps[6].name, "final-view");
}

TEST(Script, ErrorsCarryFileAndLine) {
  auto check = [](const std::string& text, const std::string& needle) {
    auto script = ParseScript(text, "bad.script");
    ASSERT_FALSE(script.ok()) << text;
    EXPECT_NE(script.error().message.find(needle), std::string::npos) << script.error().message;
    EXPECT_EQ(script.error().message.rfind("bad.script:", 0), 0u) << script.error().message;
  };
  check("wait_frames 2\nwiat_until a == 1\n", "bad.script:2: unknown command 'wiat_until' (did you mean 'wait_until'?)");
  check("wait_until a = 1\n", "unknown comparison '='");
  check("wait_until a ==\n", "expects PATH OP VALUE");
  check("wait_until a == 1 timeout=9999\n", "limited to 600");
  check("wait_until a == 1 timout=1\n", "no parameter 'timout'");
  check("expect a == 1 timeout=1\n", "no parameter 'timeout'");
  check("wait_frames -3\n", "frame count");
  check("screenshot ../escape\n", "may only hold");
  check("select_flower\n", "missing required parameter 'id'");
  check("show_panel visible=false log\n", "positional argument 'log' after key=value");
  check("try wait_frames 2\n", "try applies to actions");
  check("\n# nothing\n", "no steps");
  check(std::string("quit\n\0x\n", 8), "binary data");
  check("quit\nwait_frames 1\n", "bad.script:1: quit must be the last step");
}

TEST(Condition, PathsIndexAndSize) {
  const nlohmann::json root = {{"rig", {{"state", "Idle"}, {"pos", {1.5, 2.0, -3.0}}}},
                               {"flowers", nlohmann::json::array({{{"id", 4}}, {{"id", 7}}})},
                               {"ok", true}};
  EXPECT_EQ(*LookupPath(root, "rig.state"), "Idle");
  EXPECT_EQ(*LookupPath(root, "rig.pos[2]"), -3.0);
  EXPECT_EQ(*LookupPath(root, "flowers[-1].id"), 7);
  EXPECT_EQ(*LookupPath(root, "flowers.size"), 2);
  const nlohmann::json settings = {{"settings", {{"camera.show_mask", false}, {"camera", {{"x", 1}}}}}};
  EXPECT_EQ(*LookupPath(settings, "settings.camera.show_mask"), false) << "keys may contain dots";
  EXPECT_EQ(*LookupPath(settings, "settings.camera.x"), 1);
  std::string why;
  EXPECT_FALSE(LookupPath(root, "flowers[5].id", &why));
  EXPECT_NE(why.find("2 element(s)"), std::string::npos) << why;
  EXPECT_FALSE(LookupPath(root, "rig.speed", &why));
  EXPECT_NE(why.find("has no 'speed'"), std::string::npos) << why;
}

TEST(Condition, ComparesNumbersNumericallyAndTextExactly) {
  const nlohmann::json root = {{"n", 10}, {"s", "Idle"}, {"b", false}};
  EXPECT_TRUE(Evaluate({"n", CompareOp::kGreater, "9.5"}, root).holds);
  EXPECT_FALSE(Evaluate({"n", CompareOp::kLess, "9.5"}, root).holds);
  EXPECT_TRUE(Evaluate({"n", CompareOp::kEqual, "10.0"}, root).holds);
  EXPECT_TRUE(Evaluate({"s", CompareOp::kEqual, "Idle"}, root).holds);
  EXPECT_FALSE(Evaluate({"s", CompareOp::kEqual, "idle"}, root).holds);
  EXPECT_TRUE(Evaluate({"s", CompareOp::kNotEqual, "Alarm"}, root).holds);
  EXPECT_FALSE(Evaluate({"s", CompareOp::kLess, "Z"}, root).holds);
  EXPECT_TRUE(Evaluate({"b", CompareOp::kEqual, "false"}, root).holds);
  EXPECT_TRUE(Evaluate({"b", CompareOp::kEqual, "0"}, root).holds);
  const auto missing = Evaluate({"x.y", CompareOp::kEqual, "1"}, root);
  EXPECT_FALSE(missing.holds);
  EXPECT_NE(missing.description.find("has no 'x'"), std::string::npos);
}

}  // namespace
}  // namespace anthesis::gui
