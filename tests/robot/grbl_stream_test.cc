#include "robot/grbl_stream.h"

#include <gtest/gtest.h>

namespace anthesis::robot::grbl {
namespace {

StreamLine Line(const std::string& text, uint64_t owner = 0) {
  StreamLine l;
  l.text = text;
  l.exclusive = NeedsExclusiveSend(text);
  l.synchronising = IsSynchronising(text);
  l.owner = owner;
  return l;
}

TEST(GrblStream, KeepsTheRxBufferFullButNeverOverfull) {
  StreamAccounting s(128);
  // 20 lines of 19 bytes + newline = 20 bytes each: 6 fit in 127 bytes (120), the 7th does not.
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(s.Enqueue(Line("G1X-100.000Y-20.000")).ok());
  int sent = 0;
  while (s.TakeSendable()) ++sent;
  EXPECT_EQ(sent, 6);
  EXPECT_EQ(s.in_flight_bytes(), 120u);
  EXPECT_LE(s.in_flight_bytes(), s.capacity());
  // One answer frees one line's bytes: exactly one more fits.
  auto done = s.OnAnswer(true, 0);
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->outcome, LineOutcome::kOk);
  EXPECT_TRUE(s.TakeSendable().has_value());
  EXPECT_FALSE(s.TakeSendable().has_value());
  EXPECT_EQ(s.max_in_flight_bytes(), 120u);
}

TEST(GrblStream, MatchesAnswersToLinesInOrder) {
  StreamAccounting s(128);
  const uint64_t a = *s.Enqueue(Line("G0X1"));
  const uint64_t b = *s.Enqueue(Line("G0X2"));
  const uint64_t c = *s.Enqueue(Line("G0Q3"));
  while (s.TakeSendable()) {
  }
  auto first = s.OnAnswer(true, 0);
  auto second = s.OnAnswer(true, 0);
  auto third = s.OnAnswer(false, 20);
  EXPECT_EQ(first->line.id, a);
  EXPECT_EQ(second->line.id, b);
  EXPECT_EQ(third->line.id, c);
  EXPECT_EQ(third->outcome, LineOutcome::kError);
  EXPECT_EQ(third->error_code, 20);
  auto stray = s.OnAnswer(true, 0);
  EXPECT_FALSE(stray.ok());  // an `ok` with nothing in flight is reported, not matched
}

TEST(GrblStream, ExclusiveLinesTravelAlone) {
  StreamAccounting s(128);
  ASSERT_TRUE(s.Enqueue(Line("G0X1")).ok());
  ASSERT_TRUE(s.Enqueue(Line("$110=500")).ok());  // EEPROM write
  ASSERT_TRUE(s.Enqueue(Line("G0X2")).ok());
  EXPECT_TRUE(s.TakeSendable().has_value());
  EXPECT_FALSE(s.TakeSendable().has_value());  // the setting waits for an empty buffer
  ASSERT_TRUE(s.OnAnswer(true, 0).ok());
  auto setting = s.TakeSendable();
  ASSERT_TRUE(setting.has_value());
  EXPECT_EQ(setting->text, "$110=500");
  EXPECT_FALSE(s.TakeSendable().has_value());  // nothing follows it until it is answered
  ASSERT_TRUE(s.OnAnswer(true, 0).ok());
  EXPECT_TRUE(s.TakeSendable().has_value());
}

TEST(GrblStream, ResetAndDisconnectAccountForEveryLine) {
  StreamAccounting s(128);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(s.Enqueue(Line("G1X" + std::to_string(i) + "0.000F100")).ok());
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(s.TakeSendable().has_value());
  ASSERT_TRUE(s.OnAnswer(true, 0).ok());
  const auto dropped = s.DropAll();
  ASSERT_EQ(dropped.size(), 9u);
  int unconfirmed = 0, not_sent = 0;
  for (const auto& d : dropped) {
    unconfirmed += d.outcome == LineOutcome::kUnconfirmed;
    not_sent += d.outcome == LineOutcome::kNotSent;
  }
  EXPECT_EQ(unconfirmed, 3);
  EXPECT_EQ(not_sent, 6);
  EXPECT_TRUE(s.idle());
  EXPECT_EQ(s.in_flight_bytes(), 0u);
}

TEST(GrblStream, DropsQueuedLinesOfOneOwner) {
  StreamAccounting s(128);
  ASSERT_TRUE(s.Enqueue(Line("G0X1", 7)).ok());
  ASSERT_TRUE(s.Enqueue(Line("G0X2", 8)).ok());
  ASSERT_TRUE(s.Enqueue(Line("G0X3", 7)).ok());
  const auto dropped = s.DropQueued(7);
  EXPECT_EQ(dropped.size(), 2u);
  EXPECT_EQ(s.queued_count(), 1u);
  EXPECT_EQ(s.queued().front().owner, 8u);
}

TEST(GrblStream, RefusesALineLongerThanTheBuffer) {
  StreamAccounting s(128);
  EXPECT_FALSE(s.Enqueue(Line(std::string(127, 'X'))).ok());
  EXPECT_TRUE(s.Enqueue(Line(std::string(126, 'X'))).ok());
  s.set_rx_buffer_bytes(1024);  // grblHAL
  EXPECT_TRUE(s.Enqueue(Line(std::string(500, 'X'))).ok());
}

TEST(GrblStream, KnowsWhichLinesSynchronise) {
  EXPECT_TRUE(IsSynchronising("G4P0.5"));
  EXPECT_TRUE(IsSynchronising("M8"));
  EXPECT_TRUE(IsSynchronising("N10M3S1000"));
  EXPECT_TRUE(IsSynchronising("M65P0"));
  EXPECT_TRUE(IsSynchronising("$H"));
  EXPECT_FALSE(IsSynchronising("G1X10F100"));
  EXPECT_FALSE(IsSynchronising("G40"));
  EXPECT_FALSE(IsSynchronising("$J=G91X1F100"));
  EXPECT_TRUE(NeedsExclusiveSend("$X"));
  EXPECT_TRUE(NeedsExclusiveSend("G10L20P1X0"));
  EXPECT_FALSE(NeedsExclusiveSend("$$"));
  EXPECT_FALSE(NeedsExclusiveSend("G1X1"));
}

}  // namespace
}  // namespace anthesis::robot::grbl
