#include "robot/grbl_protocol.h"

#include <gtest/gtest.h>

namespace anthesis::robot::grbl {
namespace {

TEST(GrblStatus, ParsesAFullGrblReport) {
  auto r = ParseStatusReport(
      "<Hold:1|MPos:-10.500,2.000,-0.125|Bf:15,128|Ln:42|FS:1500,8000|Pn:XZP|WCO:1.000,2.000,3.000>");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->state, MachineState::kHold);
  EXPECT_EQ(r->substate, 1);
  EXPECT_EQ(r->state_text, "Hold:1");
  ASSERT_EQ(r->mpos.size(), 3u);
  EXPECT_DOUBLE_EQ(r->mpos[0], -10.5);
  EXPECT_DOUBLE_EQ(r->mpos[2], -0.125);
  EXPECT_EQ(*r->planner_free, 15);
  EXPECT_EQ(*r->rx_free, 128);
  EXPECT_EQ(*r->line_number, 42);
  EXPECT_DOUBLE_EQ(*r->feed, 1500);
  EXPECT_DOUBLE_EQ(*r->spindle, 8000);
  EXPECT_TRUE(r->PinTriggered('X'));
  EXPECT_TRUE(r->PinTriggered('P'));
  EXPECT_FALSE(r->PinTriggered('Y'));
  ASSERT_EQ(r->wco.size(), 3u);
  EXPECT_DOUBLE_EQ(r->wco[2], 3.0);
  EXPECT_FALSE(r->overrides.has_value());
}

TEST(GrblStatus, ParsesWorkPositionOverridesAndAccessories) {
  auto r = ParseStatusReport("<Idle|WPos:1.000,2.000,3.000|F:0|Ov:120,50,100|A:SFM>");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->state, MachineState::kIdle);
  EXPECT_EQ(r->substate, -1);
  EXPECT_TRUE(r->mpos.empty());
  ASSERT_EQ(r->wpos.size(), 3u);
  EXPECT_FALSE(r->spindle.has_value());  // F: has no spindle speed
  ASSERT_TRUE(r->overrides.has_value());
  EXPECT_EQ((*r->overrides)[0], 120);
  EXPECT_EQ((*r->overrides)[1], 50);
  EXPECT_EQ(*r->accessories, "SFM");
}

TEST(GrblStatus, KeepsGrblHalExtrasAndSixAxes) {
  auto r = ParseStatusReport(
      "<Jog|MPos:1.000,2.000,3.000,4.000,5.000,6.000|Bf:35,1023|FS:600,0|Pn:A|H:1,7|SD:0,>");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->state, MachineState::kJog);
  EXPECT_EQ(r->mpos.size(), 6u);
  EXPECT_DOUBLE_EQ(r->mpos[5], 6.0);
  ASSERT_EQ(r->other_fields.size(), 2u);
  EXPECT_EQ(r->other_fields[0].first, "H");
  EXPECT_EQ(r->other_fields[0].second, "1,7");
}

TEST(GrblStatus, AllStatesAndDoorSubstates) {
  for (const char* state : {"Idle", "Run", "Hold:0", "Jog", "Alarm", "Door:2", "Check", "Home", "Sleep"}) {
    auto r = ParseStatusReport(std::string("<") + state + "|MPos:0,0,0|FS:0,0>");
    ASSERT_TRUE(r.ok()) << state;
    EXPECT_NE(r->state, MachineState::kUnknown);
  }
  EXPECT_EQ(ParseStatusReport("<Door:2|MPos:0,0,0>")->substate, 2);
}

TEST(GrblStatus, RejectsMalformedReports) {
  EXPECT_FALSE(ParseStatusReport("<Idle|MPos:1.0,abc,3>").ok());
  EXPECT_FALSE(ParseStatusReport("<Dancing|MPos:0,0,0>").ok());
  EXPECT_FALSE(ParseStatusReport("<Idle|FS:0,0>").ok());  // no position
  EXPECT_FALSE(ParseStatusReport("<Idle|MPos:0,0,0").ok());  // no closing chevron
  EXPECT_FALSE(ParseStatusReport("<Idle|MPos:0,0,0|FS:1,2,3>").ok());
  EXPECT_FALSE(ParseStatusReport("<Idle|MPos:0,0,0|Ov:100,100>").ok());
  EXPECT_FALSE(ParseStatusReport("<Idle|MPos:0,0,0|Pn:X1>").ok());
  EXPECT_FALSE(ParseStatusReport("<Idle|MPos:nan,0,0>").ok());
  EXPECT_FALSE(ParseStatusReport("<Hold:x|MPos:0,0,0>").ok());
  EXPECT_FALSE(ParseStatusReport("<Idle|:3|MPos:0,0,0>").ok());
  EXPECT_FALSE(ParseStatusReport("<>").ok());
  // Found by the fuzzer: a huge buffer count must be rejected, not cast to int.
  EXPECT_FALSE(ParseStatusReport("<Jog|WPos:1,2,3|Bf:35,10000000000000023>").ok());
}

TEST(GrblBanner, RecognisesGrblGrblHalAndFluidNc) {
  auto grbl = ParseBanner("Grbl 1.1h ['$' for help]");
  ASSERT_TRUE(grbl.has_value());
  EXPECT_EQ(grbl->firmware, "Grbl");
  EXPECT_EQ(grbl->major, 1);
  EXPECT_EQ(grbl->minor, 1);
  EXPECT_EQ(grbl->revision, 'h');
  EXPECT_TRUE(grbl->IsAtLeast11());
  auto hal = ParseBanner("GrblHAL 1.1f ['$' or '$HELP' for help]");
  ASSERT_TRUE(hal.has_value());
  EXPECT_EQ(hal->firmware, "GrblHAL");
  auto fluid = ParseBanner("Grbl 3.7 [FluidNC v3.7.8 (wifi) '$' for help]");
  ASSERT_TRUE(fluid.has_value());
  EXPECT_EQ(fluid->major, 3);
  EXPECT_TRUE(fluid->IsAtLeast11());
  auto old = ParseBanner("Grbl 0.9j ['$' for help]");
  ASSERT_TRUE(old.has_value());
  EXPECT_FALSE(old->IsAtLeast11());
  EXPECT_FALSE(ParseBanner("Grbl is great").has_value());
  EXPECT_FALSE(ParseBanner("Grblx 1.1h ['$' for help]").has_value());
  EXPECT_FALSE(ParseBanner("Grbl 1.1h").has_value());
}

TEST(GrblMessages, ClassifiesEveryKind) {
  struct Case {
    const char* line;
    MessageKind kind;
  };
  const Case cases[] = {
      {"", MessageKind::kEmpty},
      {"ok", MessageKind::kOk},
      {"error:20", MessageKind::kError},
      {"ALARM:1", MessageKind::kAlarm},
      {"<Idle|MPos:0.000,0.000,0.000|FS:0,0>", MessageKind::kStatus},
      {"Grbl 1.1h ['$' for help]", MessageKind::kBanner},
      {"[MSG:Caution: Unlocked]", MessageKind::kFeedback},
      {"[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]", MessageKind::kParserState},
      {"[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]", MessageKind::kHelp},
      {"[G54:0.000,0.000,0.000]", MessageKind::kParameter},
      {"[TLO:0.000]", MessageKind::kParameter},
      {"[PRB:1.000,2.000,3.000:1]", MessageKind::kParameter},
      {"[VER:1.1h.20190825:]", MessageKind::kVersion},
      {"[OPT:VM,15,128]", MessageKind::kOptions},
      {"[echo:G1X0.540Y10.4F100]", MessageKind::kEcho},
      {"[AXS:3:XYZ]", MessageKind::kBracketOther},
      {"$110=500.000", MessageKind::kSetting},
      {"$N0=G54", MessageKind::kStartupLine},
      {">G54G20:ok", MessageKind::kStartupRun},
      {">G54G20:error:7", MessageKind::kStartupRun},
      {"\x01\x02junk", MessageKind::kUnknown},
      {"okay", MessageKind::kUnknown},
      {"ALARM:x", MessageKind::kUnknown},
  };
  for (const auto& c : cases) {
    const Message m = ParseLine(c.line);
    EXPECT_EQ(m.kind, c.kind) << "'" << c.line << "' parsed as " << MessageKindName(m.kind);
  }
}

TEST(GrblMessages, CarriesTheValues) {
  EXPECT_EQ(ParseLine("error:15").code, 15);
  EXPECT_EQ(ParseLine("ALARM:9").code, 9);
  const Message setting = ParseLine("$130=1200.000");
  EXPECT_EQ(setting.setting_id, 130);
  EXPECT_EQ(setting.text, "1200.000");
  const Message prb = ParseLine("[PRB:1.000,2.000,3.000:1]");
  EXPECT_EQ(prb.name, "PRB");
  ASSERT_EQ(prb.values.size(), 3u);
  EXPECT_TRUE(prb.probe_ok);
  const Message opt = ParseLine("[OPT:VNMSL,35,1024,6,0]");
  EXPECT_EQ(*opt.option_planner_blocks, 35);
  EXPECT_EQ(*opt.option_rx_bytes, 1024);
  EXPECT_FALSE(ParseLine("[OPT:V]").option_rx_bytes.has_value());  // older 1.1 builds
  const Message startup = ParseLine(">G54G20:error:7");
  EXPECT_EQ(startup.text, "G54G20");
  EXPECT_EQ(startup.code, 7);
  EXPECT_EQ(ParseLine("[MSG:Reset to continue]").text, "Reset to continue");
}

TEST(GrblMessages, ErrorAndAlarmTexts) {
  EXPECT_NE(ErrorText(9).find("locked out"), std::string::npos);
  EXPECT_NE(ErrorText(15).find("travel"), std::string::npos);
  EXPECT_NE(ErrorText(22).find("feed"), std::string::npos);
  EXPECT_EQ(ErrorText(99), "unknown error 99");
  EXPECT_NE(AlarmText(1).find("hard limit"), std::string::npos);
  EXPECT_NE(AlarmText(2).find("soft limit"), std::string::npos);
  EXPECT_NE(AlarmText(9).find("homing"), std::string::npos);
  EXPECT_NE(AlarmText(11).find("homing required"), std::string::npos);
  EXPECT_TRUE(AlarmLosesPosition(1));
  EXPECT_FALSE(AlarmLosesPosition(2));
}

TEST(GrblLines, AssemblesLinesSplitAcrossReads) {
  LineAssembler a;
  std::vector<std::string> lines;
  a.Feed("o", lines);
  a.Feed("k\r", lines);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "ok");
  a.Feed("\n<Idle|MPos:0", lines);  // the LF of CR LF must not make an empty line
  EXPECT_EQ(lines.size(), 1u);
  EXPECT_EQ(a.partial(), "<Idle|MPos:0");
  a.Feed(".000,0,0>\r\nerror:2\nok\r\n", lines);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[1], "<Idle|MPos:0.000,0,0>");
  EXPECT_EQ(lines[2], "error:2");
  EXPECT_EQ(lines[3], "ok");
  // GRBL prints "\r\nGrbl ..." after a reset: an empty line, then the banner.
  lines.clear();
  a.Feed("\r\nGrbl 1.1h ['$' for help]\r\n", lines);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "");
}

TEST(GrblLines, DropsBinaryGarbageAndCutsRunawayLines) {
  LineAssembler a(64);
  std::vector<std::string> lines;
  a.Feed(std::string("o\x00\xff\x1bk\r\n", 7), lines);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "ok");
  EXPECT_EQ(a.dropped_bytes(), 3u);
  lines.clear();
  a.Feed(std::string(200, 'z'), lines);
  EXPECT_EQ(lines.size(), 3u);  // 3 x 64 cut, 8 left
  EXPECT_EQ(a.partial().size(), 8u);
}

TEST(GrblLines, PreparesLinesLikeGrblsPreParser) {
  auto p = PrepareLine("g1 x10.5 (move) y-2 ; comment ?!~", 79);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->text, "G1X10.5Y-2");
  auto with_paren_bang = PrepareLine("G0 X1 (stop! now?)", 79);
  ASSERT_TRUE(with_paren_bang.ok());  // real-time characters inside a comment are never sent
  EXPECT_EQ(with_paren_bang->text, "G0X1");
  EXPECT_FALSE(PrepareLine("G1 X10 !", 79).ok());
  EXPECT_FALSE(PrepareLine("G1 X10 ? ", 79).ok());
  EXPECT_FALSE(PrepareLine("G1 X~", 79).ok());
  EXPECT_FALSE(PrepareLine(std::string("G1 X\x85", 5), 79).ok());
  EXPECT_FALSE(PrepareLine("G1 X1\nG1 X2", 79).ok());
  EXPECT_FALSE(PrepareLine("G1 (unclosed", 79).ok());
  EXPECT_TRUE(PrepareLine("G1 X1\r\n", 79).ok());
  EXPECT_FALSE(PrepareLine(std::string(80, 'X'), 79).ok());
  EXPECT_TRUE(PrepareLine(std::string(79, 'X'), 79).ok());
  EXPECT_EQ(PrepareLine("$J=G91 X1 F100", 79)->text, "$J=G91X1F100");
  EXPECT_TRUE(PrepareLine("  ", 79)->empty());
}

TEST(GrblLines, FormatsNumbersCompactly) {
  EXPECT_EQ(FormatNumber(10.0), "10");
  EXPECT_EQ(FormatNumber(-2.5), "-2.5");
  EXPECT_EQ(FormatNumber(0.0004), "0");
  EXPECT_EQ(FormatNumber(-0.0004), "0");
  EXPECT_EQ(FormatNumber(1.23456, 3), "1.235");
  EXPECT_EQ(FormatNumber(100.0, 1), "100");
}

TEST(GrblRealtime, IdentifiesRealtimeBytes) {
  EXPECT_TRUE(IsRealtimeByte('?'));
  EXPECT_TRUE(IsRealtimeByte('!'));
  EXPECT_TRUE(IsRealtimeByte('~'));
  EXPECT_TRUE(IsRealtimeByte(0x18));
  EXPECT_TRUE(IsRealtimeByte(0x85));
  EXPECT_TRUE(IsRealtimeByte(0x91));
  EXPECT_FALSE(IsRealtimeByte('G'));
  EXPECT_FALSE(IsRealtimeByte('$'));
}

}  // namespace
}  // namespace anthesis::robot::grbl
