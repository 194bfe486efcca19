// The real stereo chessboard views in ../shared/data/chessboard-stereo (skipped when absent).
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "calibration/calibration_report.h"
#include "calibration/chessboard.h"
#include "calibration/mono_calibration.h"
#include "calibration/opencv_baseline.h"
#include "calibration/stereo_calibration.h"
#include "tests/support/test_data.h"

namespace anthesis::calibration {
namespace {

const ChessboardSpec kBoard{9, 6, 1.0};  // square size unknown: square units

struct Side {
  std::vector<BoardObservation> ours;   // our detector, every view it finds
  std::vector<BoardObservation> ours_common;   // views both detectors find
  std::vector<BoardObservation> plain_common;  // plain OpenCV's corners of those views
  std::vector<std::optional<BoardObservation>> by_index;
};

Side Load(const std::filesystem::path& dir, const char* side, bool with_plain_opencv) {
  Side out;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%s%02d.jpg", side, i);
    const cv::Mat image = cv::imread((dir / name).string(), cv::IMREAD_GRAYSCALE);
    EXPECT_FALSE(image.empty()) << name;
    auto ours = DetectChessboard(image, kBoard);
    if (!ours.ok()) {
      ADD_FAILURE() << name << ": " << ours.error().message;
      return out;
    }
    out.by_index.emplace_back();
    if (ours->found) {
      out.ours.push_back(BoardObservation::FromCorners(name, image.size(), ours->corners, kBoard));
      out.by_index.back() = out.ours.back();
    }
    if (!with_plain_opencv) continue;
    auto plain = PlainOpenCvDetect(image, kBoard);  // the classic detector: slow on some views
    if (!plain.ok()) {
      ADD_FAILURE() << name << ": " << plain.error().message;
      return out;
    }
    if (ours->found && plain->found) {
      out.ours_common.push_back(out.ours.back());
      out.plain_common.push_back(BoardObservation::FromCorners(name, image.size(), plain->corners, kBoard));
    }
  }
  return out;
}

TEST(RealChessboard, MonoBeatsPlainOpenCvOnTheSameViews) {
  ANTHESIS_REQUIRE_DATA(dir, "chessboard-stereo");
  for (const char* side : {"left", "right"}) {
    const Side data = Load(dir, side, true);
    EXPECT_EQ(data.ours.size(), 14u) << side << ": our detector finds every view";
    ASSERT_GE(data.ours_common.size(), 12u) << side;
    auto plain = PlainOpenCvCalibration(data.plain_common, LensModel::kPinhole5, 5);
    ASSERT_TRUE(plain.ok()) << plain.error().message;
    auto ours = CalibrateMono(data.ours_common);
    ASSERT_TRUE(ours.ok()) << ours.error().message;
    auto heldout = CrossValidate(data.ours_common, SolveOptions{}, 5);
    ASSERT_TRUE(heldout.ok());
    EXPECT_LT(plain->rms_px, 0.2) << side;  // the data is what SOURCE.md says
    EXPECT_LE(ours->rms_all_px, plain->rms_px) << side;
    EXPECT_LE(heldout->heldout_rms_px, plain->heldout_rms_px) << side;
    for (const ParameterEstimate& p : ours->intrinsics) EXPECT_TRUE(std::isfinite(p.std_dev)) << side << " " << p.name;
    EXPECT_LT(ours->StdDev("fx"), 3.0);
  }
}

TEST(RealChessboard, StereoEpipolarErrorAfterRectification) {
  ANTHESIS_REQUIRE_DATA(dir, "chessboard-stereo");
  const Side left = Load(dir, "left", false);
  const Side right = Load(dir, "right", false);
  std::vector<StereoPair> pairs;
  for (size_t i = 0; i < 14; ++i) pairs.push_back({"pair " + std::to_string(i + 1), left.by_index[i], right.by_index[i]});
  auto stereo = CalibrateStereo(pairs);
  ASSERT_TRUE(stereo.ok()) << stereo.error().message;
  EXPECT_GE(stereo->pairs_used, 13);
  EXPECT_LE(stereo->epipolar.median_px, 0.2);
  EXPECT_LT(stereo->rms_px, 0.2);
  for (const ParameterEstimate& p : stereo->pose) EXPECT_TRUE(std::isfinite(p.std_dev)) << p.name;
}

}  // namespace
}  // namespace anthesis::calibration
