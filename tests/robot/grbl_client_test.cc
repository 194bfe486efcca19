// The GRBL client on the in-memory transport, with the test playing the controller byte by
// byte: connection, answers matched to lines, split and garbled input, character counting,
// real-time priority, alarms, disconnects.
#include "robot/grbl_client.h"

#include <algorithm>
#include <chrono>
#include <functional>
#include <thread>

#include <gtest/gtest.h>

#include "robot/memory_transport.h"

namespace anthesis::robot {
namespace {

using grbl::LineOutcome;
using Pipe = MemoryTransport::Pipe;

constexpr const char* kIdle = "<Idle|MPos:-10.000,-10.000,-10.000|FS:0,0|WCO:0.000,0.000,0.000>\r\n";

GrblClientOptions FakeOptions() {
  GrblClientOptions o;
  o.port = "fake";
  for (char letter : {'X', 'Y', 'Z'}) {
    AxisProfile a;
    a.letter = letter;
    a.min = -500.0;
    a.max = 0.0;
    a.max_rate = 3000.0;
    a.acceleration = 200.0;
    o.axes.push_back(a);
  }
  o.require_homing = false;
  o.status_poll_hz = 20.0;
  return o;
}

CommandResult Await(const CommandFuture& f, int timeout_ms = 3000) {
  if (f.wait_for(std::chrono::milliseconds(timeout_ms)) != std::future_status::ready) {
    CommandResult r;
    r.failure = MakeError(ErrorCode::kTimeout, "test wait timed out");
    return r;
  }
  return f.get();
}

class GrblClientFake : public ::testing::Test {
 protected:
  void Connect(GrblClientOptions options = FakeOptions()) {
    pipe_ = std::make_shared<Pipe>();
    auto client = GrblClient::OpenWith(options, std::make_unique<MemoryTransport>(pipe_));
    ASSERT_TRUE(client.ok()) << client.error().ToString();
    client_ = std::move(client).value();
    MemoryTransport::Send(*pipe_, "\r\nGrbl 1.1h ['$' for help]\r\n");
    ASSERT_FALSE(MemoryTransport::WaitWritten(*pipe_, "$I\n", 2000).empty());
    MemoryTransport::Send(*pipe_, "[VER:1.1h.20190825:]\r\n[OPT:VM,15,128]\r\nok\r\n");
    for (int i = 0; i < 20 && !client_->WaitReady(50).ok(); ++i) MemoryTransport::Send(*pipe_, kIdle);
    ASSERT_TRUE(client_->WaitReady(100).ok());
    MemoryTransport::TakeWritten(*pipe_);
  }
  // Lines the client wrote (real-time `?` bytes removed).
  std::string Written(const std::string& needle = "\n", int timeout_ms = 1000) {
    std::string w = MemoryTransport::WaitWritten(*pipe_, needle, timeout_ms);
    std::string lines;
    for (char c : w) {
      if (c != '?') lines.push_back(c);
    }
    return lines;
  }
  // Waits until the client has written `count` more whole lines; returns them (`?` removed).
  std::string WrittenLines(int count, int timeout_ms = 2000) {
    std::string lines;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::count(lines.begin(), lines.end(), '\n') < count && std::chrono::steady_clock::now() < deadline) {
      lines += Written("\n", 50);
    }
    return lines;
  }
  void TearDown() override {
    if (client_) client_->Close();
  }
  std::shared_ptr<Pipe> pipe_;
  std::unique_ptr<GrblClient> client_;
};

TEST_F(GrblClientFake, ConnectsOnTheBannerAndReadsTheVersion) {
  Connect();
  const MachineSnapshot s = client_->Snapshot();
  EXPECT_EQ(s.link, LinkState::kReady);
  EXPECT_EQ(s.firmware, "Grbl 1.1h");
  EXPECT_EQ(s.rx_buffer_bytes, 128);
  ASSERT_EQ(s.mpos.size(), 3u);
  EXPECT_DOUBLE_EQ(s.mpos[0], -10.0);
}

TEST_F(GrblClientFake, ConnectsToABoardThatDidNotResetThroughItsVersion) {
  pipe_ = std::make_shared<Pipe>();
  auto client = GrblClient::OpenWith(FakeOptions(), std::make_unique<MemoryTransport>(pipe_));
  ASSERT_TRUE(client.ok());
  client_ = std::move(client).value();
  ASSERT_FALSE(MemoryTransport::WaitWritten(*pipe_, "?", 1000).empty());
  MemoryTransport::Send(*pipe_, kIdle);  // no banner: it was running already
  ASSERT_FALSE(MemoryTransport::WaitWritten(*pipe_, "$I\n", 1000).empty());
  MemoryTransport::Send(*pipe_, "[VER:1.1f.20170801:]\r\n[OPT:VNMSL,35,1024,6,0]\r\nok\r\n");
  for (int i = 0; i < 20 && !client_->WaitReady(50).ok(); ++i) MemoryTransport::Send(*pipe_, kIdle);
  ASSERT_TRUE(client_->WaitReady(100).ok());
  EXPECT_EQ(client_->Snapshot().rx_buffer_bytes, 1024);  // grblHAL's buffer, from [OPT:]
}

TEST_F(GrblClientFake, RefusesFirmwareOlderThan11) {
  pipe_ = std::make_shared<Pipe>();
  client_ = std::move(GrblClient::OpenWith(FakeOptions(), std::make_unique<MemoryTransport>(pipe_))).value();
  MemoryTransport::Send(*pipe_, "\r\nGrbl 0.9j ['$' for help]\r\n");
  const Status ready = client_->WaitReady(1000);
  ASSERT_FALSE(ready.ok());
  EXPECT_NE(ready.error().message.find("GRBL 1.1 or later"), std::string::npos) << ready.error().message;
}

TEST_F(GrblClientFake, NoAnswerAtAllIsAClearTimeout) {
  GrblClientOptions o = FakeOptions();
  o.connect_timeout_ms = 300;
  pipe_ = std::make_shared<Pipe>();
  client_ = std::move(GrblClient::OpenWith(o, std::make_unique<MemoryTransport>(pipe_))).value();
  const Status ready = client_->WaitReady(2000);
  ASSERT_FALSE(ready.ok());
  EXPECT_NE(ready.error().message.find("no answer"), std::string::npos) << ready.error().message;
  EXPECT_EQ(client_->Snapshot().link, LinkState::kFailed);
}

TEST_F(GrblClientFake, MatchesOkAndErrorToTheLinesThatCausedThem) {
  Connect();
  auto a = client_->Send("G0 X-1");
  auto b = client_->Send("G0 X-2");
  auto c = client_->Send("G4 P1");
  ASSERT_NE(Written("G4P1\n").find("G0X-1\nG0X-2\nG4P1\n"), std::string::npos);
  // Answers split at odd places across reads, with a status report in between.
  MemoryTransport::Send(*pipe_, "o");
  MemoryTransport::Send(*pipe_, "k\r\n<Run|MPos:-1.000,-10.000,-10.000|FS:100,0>\r\ner");
  MemoryTransport::Send(*pipe_, "ror:20\r\nok\r\n");
  const CommandResult ra = Await(a), rb = Await(b), rc = Await(c);
  EXPECT_TRUE(ra.ok);
  EXPECT_FALSE(rb.ok);
  EXPECT_EQ(rb.error_code, 20);
  EXPECT_NE(rb.error_text.find("unsupported"), std::string::npos);
  EXPECT_EQ(rb.outcome, LineOutcome::kError);
  EXPECT_TRUE(rc.ok);
}

TEST_F(GrblClientFake, AttachesResponseLinesToTheirCommand) {
  Connect();
  auto settings = client_->ReadSettings();
  Written("$$\n");
  MemoryTransport::Send(*pipe_, "$0=10\r\n$1=25\r\n$110=3000.000\r\nok\r\n");
  const CommandResult r = Await(settings);
  ASSERT_TRUE(r.ok);
  auto parsed = ParseSettings(r);
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(parsed->size(), 3u);
  EXPECT_EQ(parsed->at(110), "3000.000");
}

TEST_F(GrblClientFake, IgnoresGarbageBetweenAnswers) {
  Connect();
  auto a = client_->Send("G0 X-5");
  Written("G0X-5\n");
  MemoryTransport::Send(*pipe_, std::string("\x13\x00\xfe\xab~~garbage<Idle|MPos:1,2\r\n[unfinished\r\nok\r\n", 45));
  EXPECT_TRUE(Await(a).ok);
  EXPECT_GE(client_->Snapshot().garbage_lines, 2u);
  EXPECT_EQ(client_->Snapshot().link, LinkState::kReady);
}

TEST_F(GrblClientFake, CountsCharactersAgainstTheRxBuffer) {
  Connect();
  std::vector<CommandFuture> futures;
  for (int i = 0; i < 20; ++i) futures.push_back(client_->Send("G1 X-100.000 Y-20.000 F3000"));
  // "G1X-100.000Y-20.000F3000\n" is 25 bytes: 5 fit in GRBL's 127, a 6th would not. The client
  // may write the five in more than one go (its thread can run between the Send calls), so wait
  // for five lines, not for the first write, and then for a sixth that must not come.
  const std::string first = WrittenLines(5);
  EXPECT_EQ(first.size(), 125u);
  EXPECT_EQ(std::count(first.begin(), first.end(), '\n'), 5) << first;
  EXPECT_EQ(Written("\n", 100), "") << "a sixth line without room for it";
  MemoryTransport::Send(*pipe_, "ok\r\n");
  EXPECT_EQ(WrittenLines(1).size(), 25u);  // one more line
  EXPECT_EQ(Written("\n", 100), "") << "only one more line";
  EXPECT_EQ(client_->Snapshot().bytes_in_flight, 125u);
  // Answer every line as it arrives, as GRBL does, until all 20 are done.
  size_t answered = 1;
  size_t received = 6;
  while (answered < 20) {
    for (; answered < received; ++answered) MemoryTransport::Send(*pipe_, "ok\r\n");
    const std::string more = Written("\n", 500);
    EXPECT_LE(client_->Snapshot().bytes_in_flight, 127u);
    for (char ch : more) received += ch == '\n';
    if (more.empty() && answered == received) break;
  }
  EXPECT_EQ(received, 20u);
  for (auto& f : futures) {
    const CommandResult r = Await(f);
    EXPECT_TRUE(r.ok) << r.Describe();
  }
}

TEST_F(GrblClientFake, RealTimeBytesJumpTheQueue) {
  Connect();
  for (int i = 0; i < 20; ++i) (void)client_->Send("G1 X-100.000 Y-20.000 F3000");
  // The buffer is full once five lines are out (in one write or several); no `ok` comes.
  const std::string full = WrittenLines(5);
  ASSERT_EQ(std::count(full.begin(), full.end(), '\n'), 5) << full;
  client_->FeedHold();
  const std::string w = MemoryTransport::WaitWritten(*pipe_, "!", 500);
  EXPECT_NE(w.find('!'), std::string::npos);
  EXPECT_EQ(w.find('\n'), std::string::npos);  // no line went out with it
  client_->SendRealtime(grbl::realtime::kFeedOverridePlus10);
  EXPECT_FALSE(MemoryTransport::WaitWritten(*pipe_, "\x91", 500).empty());
  client_->SendRealtime('G');  // not a real-time byte: ignored
}

TEST_F(GrblClientFake, AnAlarmDropsEverythingQueuedAndWaitsForAReset) {
  Connect();
  std::vector<CommandFuture> futures;
  for (int i = 0; i < 10; ++i) futures.push_back(client_->Send("G1 X-100.000 Y-20.000 F3000"));
  // The 128-byte receive buffer holds five of these lines (25 bytes without spaces); the first
  // `ok` makes room for a sixth. Wait for each before the alarm, so lines 1-5 are surely sent
  // and 6-9 surely not.
  const std::string first = WrittenLines(5);
  ASSERT_EQ(std::count(first.begin(), first.end(), '\n'), 5) << first;
  MemoryTransport::Send(*pipe_, "ok\r\n");
  const std::string fifth = WrittenLines(1);
  ASSERT_EQ(std::count(fifth.begin(), fifth.end(), '\n'), 1) << fifth;
  MemoryTransport::Send(*pipe_, "ALARM:1\r\n[MSG:Reset to continue]\r\n");
  EXPECT_TRUE(Await(futures[0]).ok);
  for (size_t i = 6; i < futures.size(); ++i) {
    const CommandResult r = Await(futures[i]);
    EXPECT_EQ(r.outcome, LineOutcome::kNotSent) << i;
    EXPECT_NE(r.failure.message.find("ALARM:1"), std::string::npos) << r.failure.message;
  }
  const MachineSnapshot s = client_->Snapshot();
  EXPECT_EQ(s.alarm, 1);
  EXPECT_TRUE(s.reset_required);
  EXPECT_FALSE(Await(client_->MoveTo({{'X', -10.0}})).ok);
  client_->SoftReset();
  EXPECT_FALSE(MemoryTransport::WaitWritten(*pipe_, "\x18", 500).empty());
  MemoryTransport::Send(*pipe_, "\r\nGrbl 1.1h ['$' for help]\r\n[MSG:'$H'|'$X' to unlock]\r\n");
  for (size_t i = 1; i < 6; ++i) {
    const CommandResult r = Await(futures[i]);
    EXPECT_EQ(r.outcome, LineOutcome::kUnconfirmed) << i;  // flushed by the reset
  }
  EXPECT_FALSE(client_->Snapshot().reset_required);
  EXPECT_EQ(client_->Snapshot().state, grbl::MachineState::kAlarm);
}

TEST_F(GrblClientFake, ADisconnectAccountsForEveryLine) {
  Connect();
  std::vector<std::string> program;
  for (int i = 1; i <= 14; ++i) program.push_back("G1 X-" + std::to_string(i) + ".000 Y-1.000 F1000");
  auto id = client_->StreamProgram(program);
  ASSERT_TRUE(id.ok()) << id.error().ToString();
  Written("\n");
  MemoryTransport::Send(*pipe_, "ok\r\nok\r\n");
  // Unplug once the client has read both answers (not after a fixed sleep: under load its
  // thread can be late, and a write failing first would lose the link before the `ok`s are read).
  auto wait_for = [](const std::function<bool()>& done) {
    for (int i = 0; i < 1000 && !done(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return done();
  };
  ASSERT_TRUE(wait_for([&] { return client_->GetProgram(*id)->answered == 2; }));
  MemoryTransport::Disconnect(*pipe_);
  ASSERT_TRUE(wait_for([&] { return client_->Snapshot().link == LinkState::kLost; }));
  const ProgramStatus p = *client_->GetProgram(*id);
  EXPECT_EQ(p.state, ProgramState::kInterrupted);
  EXPECT_EQ(p.outcomes[0], LineOutcome::kOk);
  EXPECT_EQ(p.outcomes[1], LineOutcome::kOk);
  EXPECT_EQ(p.first_unanswered, 2);
  size_t unconfirmed = 0, not_sent = 0;
  for (auto o : p.outcomes) {
    unconfirmed += o == LineOutcome::kUnconfirmed;
    not_sent += o == LineOutcome::kNotSent;
  }
  EXPECT_GT(unconfirmed, 0u);
  EXPECT_GT(not_sent, 0u);
  EXPECT_EQ(2 + unconfirmed + not_sent, p.outcomes.size());
  EXPECT_FALSE(client_->ResumeProgram(*id, {2, true}).ok());  // not connected
}

TEST_F(GrblClientFake, HomingIsRequiredWhenTheProfileSaysSo) {
  GrblClientOptions o = FakeOptions();
  o.require_homing = true;
  Connect(o);
  const CommandResult r = Await(client_->MoveTo({{'X', -10.0}}));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.message.find("not homed"), std::string::npos) << r.failure.message;
  EXPECT_TRUE(Await(client_->ReadParserState(), 100).failure.code == ErrorCode::kTimeout);  // sent, unanswered
  client_->TrustPosition();
  // The operator vouched: motion allowed (after the $G above is answered).
  MemoryTransport::Send(*pipe_, "[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]\r\nok\r\n");
  auto move = client_->MoveTo({{'X', -10.0}});
  EXPECT_NE(Written("X-10\n").find("G21G53G0X-10"), std::string::npos);
  MemoryTransport::Send(*pipe_, "ok\r\n");
  EXPECT_TRUE(Await(move).ok);
}

}  // namespace
}  // namespace anthesis::robot
