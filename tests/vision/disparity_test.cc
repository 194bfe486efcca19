#include "vision/disparity.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calibration/base/timing.h"
#include "tests/support/test_data.h"
#include "vision/census.h"
#include "vision/disparity_metrics.h"
#include "vision/internal/census_local.h"
#include "vision/internal/stereo_kernels.h"

namespace anthesis::vision {
namespace {

// Smooth random texture (blurred noise, 0..255), like a well-lit leaf surface.
cv::Mat Texture(cv::Size size, uint64_t seed, double blur = 1.5) {
  cv::Mat noise(size.height * 2, size.width * 2, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), blur * 2);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  cv::Mat texture;
  cv::resize(noise, texture, size, 0, 0, cv::INTER_AREA);
  return texture;
}

// The view of `texture` from a camera `shift` px to the right: right(x) = left(x + shift).
cv::Mat Shifted(const cv::Mat& texture32, double shift) {
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, shift, 0, 1, 0);
  cv::Mat out;
  cv::warpAffine(texture32, out, m, texture32.size(), cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  return out;
}

cv::Mat To8U(const cv::Mat& m) {
  cv::Mat out;
  m.convertTo(out, CV_8U);
  return out;
}

struct ErrorStats {
  double mean = 0;
  double rms = 0;
  double valid_share = 0;
};

ErrorStats Errors(const cv::Mat& disparity, const cv::Rect& region, double truth) {
  ErrorStats s;
  int n = 0;
  int total = 0;
  for (int y = region.y; y < region.br().y; ++y) {
    for (int x = region.x; x < region.br().x; ++x) {
      ++total;
      const float d = disparity.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      s.mean += d - truth;
      s.rms += (d - truth) * (d - truth);
      ++n;
    }
  }
  s.valid_share = static_cast<double>(n) / total;
  if (n > 0) {
    s.mean /= n;
    s.rms = std::sqrt(s.rms / n);
  }
  return s;
}

DisparityOptions Options(DisparityMethod method, int max_disparity) {
  DisparityOptions o;
  o.method = method;
  o.max_disparity = max_disparity;
  return o;
}

class DisparityMethods : public ::testing::TestWithParam<DisparityMethod> {};

TEST_P(DisparityMethods, IntegerShiftIsRecoveredExactly) {
  const cv::Mat texture = Texture({320, 240}, 1);
  const cv::Mat left = To8U(texture);
  const cv::Mat right = To8U(Shifted(texture, 7.0));
  const auto result = ComputeDisparity(left, right, Options(GetParam(), 31));
  ASSERT_TRUE(result.ok()) << result.error().message;
  ASSERT_EQ(result->disparity.type(), CV_32FC1);
  const ErrorStats e = Errors(result->disparity, cv::Rect(40, 10, 270, 220), 7.0);
  EXPECT_GT(e.valid_share, 0.99);
  EXPECT_LT(std::abs(e.mean), 0.01);
  EXPECT_LT(e.rms, 0.1);
}

TEST_P(DisparityMethods, MinimumDisparityNarrowsTheSearch) {
  const cv::Mat texture = Texture({320, 240}, 11);
  const cv::Mat left = To8U(texture);
  const cv::Mat right = To8U(Shifted(texture, 17.4));
  DisparityOptions options = Options(GetParam(), 40);
  options.min_disparity = 12;
  const auto result = ComputeDisparity(left, right, options);
  ASSERT_TRUE(result.ok()) << result.error().message;
  const ErrorStats e = Errors(result->disparity, cv::Rect(60, 10, 250, 220), 17.4);
  EXPECT_GT(e.valid_share, 0.98);
  EXPECT_LT(e.rms, 0.1);
  // No left-image column before the minimum disparity has a right pixel to match.
  for (int y = 0; y < left.rows; y += 7) {
    for (int x = 0; x < 12; ++x) EXPECT_FALSE(std::isfinite(result->disparity.at<float>(y, x))) << x;
  }
  // ROIs agree with the full frame under the same range.
  auto matcher = StereoMatcher::Create(options);
  ASSERT_TRUE(matcher.ok());
  const auto roi = matcher->ComputeInRois(left, right, {cv::Rect(100, 80, 60, 50)});
  ASSERT_TRUE(roi.ok());
  EXPECT_LT(Errors(roi->disparity, cv::Rect(100, 80, 60, 50), 17.4).rms, 0.1);
  options.min_disparity = 40;
  EXPECT_FALSE(ComputeDisparity(left, right, options).ok());
}

TEST_P(DisparityMethods, FractionalShiftIsRecoveredToATenthOfAPixel) {
  const cv::Mat texture = Texture({320, 240}, 2);
  const cv::Mat left = To8U(texture);
  for (double shift : {5.25, 5.5, 6.3, 12.8}) {
    const cv::Mat right = To8U(Shifted(texture, shift));
    const auto result = ComputeDisparity(left, right, Options(GetParam(), 31));
    ASSERT_TRUE(result.ok());
    const ErrorStats e = Errors(result->disparity, cv::Rect(40, 10, 270, 220), shift);
    EXPECT_GT(e.valid_share, 0.98) << shift;
    EXPECT_LT(std::abs(e.mean), 0.05) << shift;
    EXPECT_LT(e.rms, 0.1) << shift;
  }
}

TEST_P(DisparityMethods, LeftRightCheckInvalidatesOcclusions) {
  // Background at disparity 4, a foreground square at 16: the background strip left of the
  // square is seen only by the left camera.
  const cv::Mat background = Texture({200, 120}, 3);
  const cv::Mat foreground = Texture({200, 120}, 4);
  cv::Mat left = background.clone();
  cv::Mat right = Shifted(background, 4.0);
  const cv::Rect square(90, 30, 60, 60);
  foreground(square).copyTo(left(square));
  Shifted(foreground, 16.0)(square - cv::Point(16, 0)).copyTo(right(square - cv::Point(16, 0)));
  DisparityOptions options = Options(GetParam(), 31);
  options.median_filter = false;
  const auto result = ComputeDisparity(To8U(left), To8U(right), options);
  ASSERT_TRUE(result.ok());
  const cv::Mat& d = result->disparity;
  // Inside the square: 16; well away from it: 4; in the occluded strip x in [78, 90): invalid.
  EXPECT_LT(Errors(d, cv::Rect(100, 40, 40, 40), 16.0).rms, 0.2);
  EXPECT_LT(Errors(d, cv::Rect(20, 10, 40, 100), 4.0).rms, 0.2);
  EXPECT_LT(Errors(d, cv::Rect(80, 40, 8, 40), 0.0).valid_share, 0.5);
  EXPECT_LT(result->density, 0.99);

  options.left_right_check = false;
  const auto unchecked = ComputeDisparity(To8U(left), To8U(right), options);
  ASSERT_TRUE(unchecked.ok());
  EXPECT_GT(Errors(unchecked->disparity, cv::Rect(80, 40, 8, 40), 0.0).valid_share, 0.9);

  options.left_right_check = true;
  options.fill_invalid = true;
  const auto filled = ComputeDisparity(To8U(left), To8U(right), options);
  ASSERT_TRUE(filled.ok());
  EXPECT_DOUBLE_EQ(filled->density, 1.0);
  // Occlusions are filled from the background side (the foreground edge may bleed a pixel).
  int filled_from_background = 0;
  for (int y = 40; y < 80; ++y) {
    for (int x = 80; x < 88; ++x) filled_from_background += std::abs(filled->disparity.at<float>(y, x) - 4.0f) < 1.0f;
  }
  EXPECT_GT(filled_from_background, 40 * 8 * 0.85);
}

TEST_P(DisparityMethods, OneAndTwoThreadsGiveTheSameMap) {
  const cv::Mat texture = Texture({160, 97}, 5);
  const cv::Mat left = To8U(texture);
  const cv::Mat right = To8U(Shifted(texture, 3.4));
  DisparityOptions options = Options(GetParam(), 20);
  options.threads = 1;
  const auto one = ComputeDisparity(left, right, options);
  options.threads = 2;
  const auto two = ComputeDisparity(left, right, options);
  ASSERT_TRUE(one.ok() && two.ok());
  cv::Mat diff = one->disparity != two->disparity;
  // inf == inf compares equal, so any difference is a real one.
  EXPECT_EQ(cv::countNonZero(diff), 0);
}

TEST_P(DisparityMethods, RoisMatchTheFullFrameInsideAndAreInvalidOutside) {
  const cv::Mat texture = Texture({320, 200}, 6);
  const cv::Mat left = To8U(texture);
  const cv::Mat right = To8U(Shifted(texture, 9.6));
  const DisparityOptions options = Options(GetParam(), 40);
  auto matcher = StereoMatcher::Create(options);
  ASSERT_TRUE(matcher.ok());
  const auto full = matcher->Compute(left, right);
  const std::vector<cv::Rect> rois = {{150, 60, 50, 40}, {20, 120, 60, 50}, {280, 150, 80, 80}};
  const auto part = matcher->ComputeInRois(left, right, rois);
  ASSERT_TRUE(full.ok() && part.ok()) << part.error().message;
  const cv::Rect image(0, 0, left.cols, left.rows);
  cv::Mat mask(left.size(), CV_8UC1, cv::Scalar(0));
  for (const cv::Rect& r : rois) mask(r & image).setTo(255);
  int inside = 0;
  int close = 0;
  for (int y = 0; y < left.rows; ++y) {
    for (int x = 0; x < left.cols; ++x) {
      const float p = part->disparity.at<float>(y, x);
      if (mask.at<uint8_t>(y, x) == 0) {
        ASSERT_FALSE(std::isfinite(p)) << x << "," << y;
        continue;
      }
      ++inside;
      const float f = full->disparity.at<float>(y, x);
      if ((std::isfinite(p) && std::isfinite(f) && std::abs(p - f) < 0.05f) || (!std::isfinite(p) && !std::isfinite(f))) {
        ++close;
      }
    }
  }
  EXPECT_GT(static_cast<double>(close) / inside, 0.97);
  EXPECT_GT(part->density, 0.9);
  // Against the truth: the ROI map is as good as the full one.
  EXPECT_LT(Errors(part->disparity, cv::Rect(150, 60, 50, 40), 9.6).rms, 0.1);
}

TEST_P(DisparityMethods, ColourAndGreyInputsAgree) {
  const cv::Mat texture = Texture({120, 80}, 7);
  cv::Mat left = To8U(texture);
  cv::Mat right = To8U(Shifted(texture, 4.0));
  cv::Mat left_bgr;
  cv::Mat right_bgr;
  cv::cvtColor(left, left_bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(right, right_bgr, cv::COLOR_GRAY2BGR);
  const auto grey = ComputeDisparity(left, right, Options(GetParam(), 15));
  const auto colour = ComputeDisparity(left_bgr, right_bgr, Options(GetParam(), 15));
  ASSERT_TRUE(grey.ok() && colour.ok());
  EXPECT_EQ(cv::countNonZero(grey->disparity != colour->disparity), 0);
}

INSTANTIATE_TEST_SUITE_P(Methods, DisparityMethods,
                         ::testing::Values(DisparityMethod::kCensus, DisparityMethod::kSgm),
                         [](const auto& info) { return std::string(DisparityMethodName(info.param)); });

// The census mode's map built image-wide from its stages (census of both images, the cost
// window sliding down the whole image, box + winners per row, then the 3x3 median), as the
// matcher computed it before it split the rows into bands that do every stage on their own.
cv::Mat CensusModeImageWide(const cv::Mat& left, const cv::Mat& right, const DisparityOptions& o) {
  const CensusOptions census{o.census_width, o.census_height, 1};
  const CensusImage l = CensusTransform(left, census).value();
  const CensusImage r = CensusTransform(right, census).value();
  std::vector<uint64_t> reversed(r.bits.size());
  for (int y = 0; y < r.height; ++y) {
    for (int x = 0; x < r.width; ++x) reversed[static_cast<size_t>(y) * r.width + x] = r.Row(y)[r.width - 1 - x];
  }
  const int n = std::min(o.max_disparity + 1, left.cols);
  const int stride = internal::CostStride(n);
  const int radius = o.aggregation_window / 2;
  internal::WinnerOptions winner;
  winner.num_disparities = n;
  winner.subpixel = o.subpixel;
  winner.left_right_check = o.left_right_check;
  winner.left_right_tolerance = o.left_right_tolerance;
  winner.uniqueness_ratio = o.uniqueness_ratio;
  internal::WinnerScratch scratch;
  std::vector<uint16_t> box(static_cast<size_t>(left.cols) * stride);
  cv::Mat map(left.size(), CV_32FC1);
  internal::CostWindow window;
  window.Start(l, reversed, n, radius, 0, 1);
  for (int y = 0; y < left.rows; ++y) {
    internal::BoxSelectDisparityRow(window.Vertical(), left.cols, stride, radius, winner, scratch, box.data(),
                                    map.ptr<float>(y));
    if (y + 1 < left.rows) window.Advance();
  }
  if (!o.median_filter) return map;
  cv::Mat filtered;
  internal::Median3x3(map, filtered);
  return filtered;
}

TEST(Disparity, CensusBandsGiveTheImageWideMapForAnyHeightAndWindow) {
  int compared = 0;
  // Heights past the sweeps' rings of descriptor rows (2r + 10 rows) and of raw rows (12 rows).
  for (const int height : {1, 2, 3, 4, 5, 8, 31, 57}) {
    const cv::Mat texture = Texture({70, height}, 20 + height);
    const cv::Mat left = To8U(texture);
    const cv::Mat right = To8U(Shifted(texture, 5.3));
    for (const int aggregation : {1, 3, 5, 9, 15}) {
      for (const bool median : {true, false}) {
        DisparityOptions o = Options(DisparityMethod::kCensus, 24);
        o.aggregation_window = aggregation;
        o.median_filter = median;
        o.census_width = aggregation == 9 ? 5 : 9;
        o.census_height = aggregation == 9 ? 5 : 7;
        const cv::Mat expected = CensusModeImageWide(left, right, o);
        // Two threads three times: the sweeps meet wherever the threads' timing puts them.
        for (const int threads : {1, 2, 2, 2}) {
          o.threads = threads;
          const auto got = ComputeDisparity(left, right, o);
          ASSERT_TRUE(got.ok()) << got.error().message;
          // inf == inf compares equal, so any difference is a real one.
          EXPECT_EQ(cv::countNonZero(got->disparity != expected), 0)
              << "height " << height << ", aggregation " << aggregation << ", median " << median << ", threads "
              << threads;
          // The bands count the density themselves.
          EXPECT_EQ(got->density, DisparityDensity(got->disparity)) << "height " << height;
          ++compared;
        }
      }
    }
  }
  EXPECT_EQ(compared, 8 * 5 * 2 * 4);
}

TEST(Disparity, CensusSweepsGiveTheImageWideMapWhereverTheyMeet) {
  int compared = 0;
  for (const int height : {1, 2, 3, 6, 31, 57}) {
    const cv::Mat texture = Texture({70, height}, 40 + height);
    const cv::Mat left = To8U(texture);
    const cv::Mat right = To8U(Shifted(texture, 4.6));
    // Every meeting row for the short images; the ends, the middle and the rings' wrap for the tall ones.
    std::vector<int> meetings;
    for (int m = 0; m <= height; ++m) {
      if (height <= 6 || m <= 3 || m >= height - 3 || m == height / 2 || m == 13 || m == 26) meetings.push_back(m);
    }
    for (const int aggregation : {1, 5, 15}) {
      for (const bool median : {true, false}) {
        for (const bool fill : {false, true}) {
          DisparityOptions o = Options(DisparityMethod::kCensus, 24);
          o.aggregation_window = aggregation;
          o.median_filter = median;
          o.fill_invalid = fill;
          o.threads = 1;
          // Without the filling the image-wide stages; with it one thread (one sweep, meeting at the bottom).
          const cv::Mat expected = fill ? ComputeDisparity(left, right, o).value().disparity
                                        : CensusModeImageWide(left, right, o);
          for (const int m : meetings) {
            const auto got = internal::CensusSweepsMeetingAt(left, right, o, m);
            ASSERT_TRUE(got.ok()) << got.error().message;
            EXPECT_EQ(cv::countNonZero(got->disparity != expected), 0)
                << "height " << height << ", meeting at " << m << ", aggregation " << aggregation << ", median "
                << median << ", fill " << fill;
            EXPECT_EQ(got->density, DisparityDensity(got->disparity)) << "height " << height << ", meeting at " << m;
            ++compared;
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 400);
  // Bad arguments are errors, not a crash.
  const cv::Mat grey(8, 40, CV_8UC1, cv::Scalar(9));
  EXPECT_FALSE(internal::CensusSweepsMeetingAt(grey, grey, Options(DisparityMethod::kCensus, 10), 9).ok());
  EXPECT_FALSE(internal::CensusSweepsMeetingAt(grey, grey, Options(DisparityMethod::kSgm, 10), 4).ok());
}

TEST(Disparity, CensusBandsOfAViewTakeTheirBorderFromTheImageAroundIt) {
  // A view into a bigger pair (as the ROI crops are): the census window's border comes from
  // the pixels around the view, in the bands as in the image-wide census.
  const cv::Mat texture = Texture({96, 52}, 31);
  const cv::Mat left = To8U(texture);
  const cv::Mat right = To8U(Shifted(texture, 6.2));
  const cv::Rect view(9, 7, 70, 33);
  DisparityOptions o = Options(DisparityMethod::kCensus, 20);
  const cv::Mat expected = CensusModeImageWide(left(view), right(view), o);
  for (const int threads : {1, 2}) {
    o.threads = threads;
    const auto got = ComputeDisparity(left(view), right(view), o);
    ASSERT_TRUE(got.ok()) << got.error().message;
    EXPECT_EQ(cv::countNonZero(got->disparity != expected), 0) << "threads " << threads;
  }
  // Not the same as an isolated copy of the view, whose border is replicated.
  const auto isolated = ComputeDisparity(left(view).clone(), right(view).clone(), o);
  ASSERT_TRUE(isolated.ok());
  EXPECT_GT(cv::countNonZero(isolated->disparity != expected), 0);
}

TEST(Disparity, CensusFillingIsTheSameOnOneAndTwoThreads) {
  const cv::Mat texture = Texture({90, 33}, 9);
  const cv::Mat left = To8U(texture);
  const cv::Mat right = To8U(Shifted(texture, 7.5));
  DisparityOptions o = Options(DisparityMethod::kCensus, 30);
  o.fill_invalid = true;
  o.threads = 1;
  const auto one = ComputeDisparity(left, right, o);
  o.threads = 2;
  const auto two = ComputeDisparity(left, right, o);
  ASSERT_TRUE(one.ok() && two.ok());
  EXPECT_EQ(cv::countNonZero(one->disparity != two->disparity), 0);
  EXPECT_EQ(two->density, DisparityDensity(two->disparity));
  // The left border's invalid columns were filled.
  EXPECT_TRUE(std::isfinite(two->disparity.at<float>(16, 0)));
}

TEST(Disparity, PaperCensusIsPixelWiseIntegerWinnerTakesAll) {
  const cv::Mat texture = Texture({160, 120}, 8);
  const auto result =
      ComputeDisparity(To8U(texture), To8U(Shifted(texture, 6.0)), DisparityOptions::PaperCensus(15));
  ASSERT_TRUE(result.ok());
  EXPECT_DOUBLE_EQ(result->density, 1.0);  // no checks: every pixel gets a value
  const cv::Mat& d = result->disparity;
  int exact = 0;
  for (int y = 10; y < 110; ++y) {
    for (int x = 30; x < 150; ++x) {
      const float v = d.at<float>(y, x);
      ASSERT_EQ(v, std::round(v));
      exact += v == 6.0f;
    }
  }
  EXPECT_GT(exact, 100 * 120 * 0.95);
}

// An SGM ROI is matched on the ROI with the windows' context and sgm_run_in_px more on each
// side (and the disparity range to its left): Compute on that crop gives its values.
TEST(Disparity, SgmRoisRunInAsManyPixelsAsAsked) {
  // The right half of the right view is another texture: no true match there, so what the
  // paths bring from farther away decides, and a longer run-in brings more.
  const cv::Mat left = To8U(Texture({260, 140}, 9, 0.8));
  cv::Mat right;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 7, 0, 1, 0);
  cv::warpAffine(left, right, shift, left.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  To8U(Texture({260, 140}, 10, 0.8))(cv::Rect(130, 0, 130, 140)).copyTo(right(cv::Rect(130, 0, 130, 140)));
  const cv::Rect roi(120, 50, 40, 30);
  cv::Mat previous;
  for (int run_in : {0, 4, 8, 16}) {
    DisparityOptions options;
    options.max_disparity = 24;
    options.sgm_run_in_px = run_in;
    auto matcher = StereoMatcher::Create(options);
    ASSERT_TRUE(matcher.ok());
    const auto part = matcher->ComputeInRois(left, right, std::vector<cv::Rect>{roi});
    ASSERT_TRUE(part.ok()) << part.error().message;
    const int cx = options.census_width / 2 + options.aggregation_window / 2 + 2 + run_in;
    const int cy = options.census_height / 2 + options.aggregation_window / 2 + 2 + run_in;
    const cv::Rect crop(roi.x - options.max_disparity - cx, roi.y - cy, roi.width + options.max_disparity + 2 * cx,
                        roi.height + 2 * cy);
    // (Views into the pair: the census window's border comes from the pixels around the crop.)
    const auto alone = matcher->Compute(left(crop), right(crop));
    ASSERT_TRUE(alone.ok());
    const cv::Mat inside = part->disparity(roi);
    const cv::Mat expected = alone->disparity(cv::Rect(roi.tl() - crop.tl(), roi.size()));
    for (int y = 0; y < roi.height; ++y) {
      for (int x = 0; x < roi.width; ++x) {
        const float a = inside.at<float>(y, x);
        const float e = expected.at<float>(y, x);
        ASSERT_TRUE(a == e || (!std::isfinite(a) && !std::isfinite(e))) << "run-in " << run_in << " at " << x << "," << y;
      }
    }
    // The run-in changes what the paths bring into the ROI.
    if (!previous.empty()) {
      EXPECT_GT(cv::countNonZero(previous != inside), 0) << "run-in " << run_in;
    }
    previous = inside.clone();
  }
  DisparityOptions bad;
  bad.sgm_run_in_px = -1;
  EXPECT_FALSE(bad.Validate().ok());
  bad.sgm_run_in_px = 65;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(Disparity, BadInputsGiveClearErrors) {
  const cv::Mat a(60, 80, CV_8UC1, cv::Scalar(10));
  const cv::Mat b(60, 81, CV_8UC1, cv::Scalar(10));
  const cv::Mat colour(60, 80, CV_8UC3, cv::Scalar(10, 10, 10));
  DisparityOptions options;
  options.max_disparity = 16;

  auto sizes = ComputeDisparity(a, b, options);
  ASSERT_FALSE(sizes.ok());
  EXPECT_NE(sizes.error().message.find("differ in size"), std::string::npos) << sizes.error().message;

  auto empty = ComputeDisparity(cv::Mat(), a, options);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().message.find("left image is empty"), std::string::npos);
  EXPECT_FALSE(ComputeDisparity(a, cv::Mat(), options).ok());

  auto types = ComputeDisparity(a, colour, options);
  ASSERT_FALSE(types.ok());
  EXPECT_NE(types.error().message.find("differ in type"), std::string::npos);

  auto floats = ComputeDisparity(cv::Mat(60, 80, CV_32FC1), cv::Mat(60, 80, CV_32FC1), options);
  ASSERT_FALSE(floats.ok());
  EXPECT_EQ(floats.error().code, ErrorCode::kUnsupported);

  options.max_disparity = 80;
  auto wide = ComputeDisparity(a, a, options);
  ASSERT_FALSE(wide.ok());
  EXPECT_NE(wide.error().message.find("not smaller than the image width"), std::string::npos);

  DisparityOptions bad;
  bad.census_width = 8;
  EXPECT_FALSE(ComputeDisparity(a, a, bad).ok());
  bad = DisparityOptions{};
  bad.sgm_paths = 6;
  EXPECT_FALSE(StereoMatcher::Create(bad).ok());
  bad = DisparityOptions{};
  bad.sgm_p2 = 1;
  EXPECT_FALSE(bad.Validate().ok());
  bad = DisparityOptions{};
  bad.max_disparity = 0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = DisparityOptions{};
  bad.aggregation_window = 4;
  EXPECT_FALSE(bad.Validate().ok());

  options.max_disparity = 16;
  auto outside = ComputeDisparityInRois(a, a, {cv::Rect(100, 100, 10, 10)}, options);
  ASSERT_FALSE(outside.ok());
  EXPECT_NE(outside.error().message.find("outside the image"), std::string::npos);
}

TEST(Disparity, NamesParseBack) {
  for (auto m : {DisparityMethod::kCensus, DisparityMethod::kSgm}) {
    EXPECT_EQ(*ParseDisparityMethod(DisparityMethodName(m)), m);
  }
  for (auto f : {SubpixelFit::kNone, SubpixelFit::kParabola, SubpixelFit::kEquiangular}) {
    EXPECT_EQ(*ParseSubpixelFit(SubpixelFitName(f)), f);
  }
  EXPECT_FALSE(ParseDisparityMethod("bm").ok());
  EXPECT_FALSE(ParseSubpixelFit("cubic").ok());
}

// Floors on real data (Middlebury tsukuba and venus), when the data is present.
TEST(DisparityMiddlebury, ScoresStayBelowFloors) {
  ANTHESIS_REQUIRE_DATA(dir, "middlebury");
  struct Scene {
    const char* name;
    const char* left;
    const char* right;
    const char* truth;
    double scale;
    int max_disparity;
    double sgm_bad2;     // floors: about 1.5x what the defaults score today
    double census_bad2;
  };
  const Scene scenes[] = {{"tsukuba", "im3.png", "im4.png", "disp3.pgm", 16, 15, 0.09, 0.20},
                          {"venus", "im2.png", "im6.png", "disp2.pgm", 8, 31, 0.08, 0.15}};
  for (const Scene& s : scenes) {
    const cv::Mat left = cv::imread((dir / s.name / s.left).string());
    const cv::Mat right = cv::imread((dir / s.name / s.right).string());
    const cv::Mat truth8 = cv::imread((dir / s.name / s.truth).string(), cv::IMREAD_GRAYSCALE);
    if (left.empty() || right.empty() || truth8.empty()) GTEST_SKIP() << s.name << " images missing";
    cv::Mat truth;
    truth8.convertTo(truth, CV_32F, 1.0 / s.scale);
    for (auto method : {DisparityMethod::kSgm, DisparityMethod::kCensus}) {
      const auto result = ComputeDisparity(left, right, Options(method, s.max_disparity));
      ASSERT_TRUE(result.ok());
      const auto score = ScoreDisparity(result->disparity, truth);
      ASSERT_TRUE(score.ok());
      const double floor = method == DisparityMethod::kSgm ? s.sgm_bad2 : s.census_bad2;
      EXPECT_LT(score->bad2, floor) << s.name << " " << DisparityMethodName(method);
    }
  }
}

}  // namespace
}  // namespace anthesis::vision
