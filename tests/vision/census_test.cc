#include "vision/census.h"

#include <gtest/gtest.h>

#include "vision/internal/stereo_kernels.h"

namespace anthesis::vision {
namespace {

cv::Mat Image3x3() { return (cv::Mat_<uint8_t>(3, 3) << 1, 2, 3, 4, 5, 6, 7, 8, 9); }

TEST(Census, CentreBitsFollowRowMajorNeighbourOrder) {
  const auto census = CensusTransform(Image3x3(), {3, 3, 1});
  ASSERT_TRUE(census.ok()) << census.error().message;
  EXPECT_EQ(census->bit_count, 8);
  // Centre 5; neighbours 1 2 3 4 | 6 7 8 9: bit k set when 5 <= neighbour k.
  EXPECT_EQ(census->At(1, 1), 0b11110000u);
}

TEST(Census, BordersReplicateTheNearestPixel) {
  const auto census = CensusTransform(Image3x3(), {3, 3, 1});
  ASSERT_TRUE(census.ok());
  // Top-left 1: every (replicated) neighbour is >= 1.
  EXPECT_EQ(census->At(0, 0), 0xFFu);
  // Bottom-right 9: neighbours 5 6 6 | 8 9 | 8 9 9 (replicated): only the equal ones set.
  // Order: (-1,-1)=5 (0,-1)=6 (1,-1)=6 (-1,0)=8 (1,0)=9 (-1,1)=8 (0,1)=9 (1,1)=9.
  EXPECT_EQ(census->At(2, 2), 0b11010000u);
}

TEST(Census, EqualNeighboursSetTheirBit) {
  const cv::Mat flat(5, 5, CV_8UC1, cv::Scalar(77));
  const auto census = CensusTransform(flat, {5, 5, 1});
  ASSERT_TRUE(census.ok());
  EXPECT_EQ(census->bit_count, 24);
  EXPECT_EQ(census->At(2, 2), (uint64_t{1} << 24) - 1);  // 24 bits set, none above
}

TEST(Census, NineBySevenUsesSixtyTwoBitsAndLeavesTheRestZero) {
  cv::Mat image(20, 30, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  const auto census = CensusTransform(image, {9, 7, 2});
  ASSERT_TRUE(census.ok());
  EXPECT_EQ(census->bit_count, 62);
  for (uint64_t bits : census->bits) EXPECT_EQ(bits >> 62, 0u);
}

TEST(Census, MatchesADirectComputationOnRandomImages) {
  // The vectorised comparisons' blocks of 32 and the interleave's of 16, rows below 32 and 16
  // (a scalar tail) and rows whose last block overlaps the one before it.
  for (int cols : {15, 23, 32, 53, 100}) {
  cv::Mat image(17, cols, CV_8UC1);
  cv::RNG rng(11);
  rng.fill(image, cv::RNG::UNIFORM, 0, 8);  // few levels: many equal neighbours
  for (const auto& [w, h] : {std::pair{3, 3}, std::pair{7, 5}, std::pair{9, 7}, std::pair{5, 13}}) {
    const auto census = CensusTransform(image, {w, h, 2});
    ASSERT_TRUE(census.ok()) << w << "x" << h;
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        uint64_t expected = 0;
        int k = 0;
        for (int dy = -h / 2; dy <= h / 2; ++dy) {
          for (int dx = -w / 2; dx <= w / 2; ++dx) {
            if (dx == 0 && dy == 0) continue;
            const int yy = std::clamp(y + dy, 0, image.rows - 1);
            const int xx = std::clamp(x + dx, 0, image.cols - 1);
            if (image.at<uint8_t>(y, x) <= image.at<uint8_t>(yy, xx)) expected |= uint64_t{1} << k;
            ++k;
          }
        }
        ASSERT_EQ(census->At(x, y), expected) << w << "x" << h << " at " << x << "," << y << " cols " << cols;
      }
    }
  }
  }
}

TEST(Census, RowsIntoTheCallersMemoryAreTheTransformsRowsReversedOrNot) {
  // The vectorised blocks (32 comparisons, 16 interleaved), scalar tails below them and the
  // overlapping last blocks.
  for (int cols : {1, 2, 15, 16, 17, 23, 33, 53, 100}) {
    cv::Mat image(17, cols, CV_8UC1);
    cv::RNG rng(5 + cols);
    rng.fill(image, cv::RNG::UNIFORM, 0, 8);
    const CensusOptions options{9, 7, 1};
    const auto census = CensusTransform(image, options);
    ASSERT_TRUE(census.ok());
    cv::Mat padded;
    CensusImage sized;
    internal::CensusPrepare(image, options, padded, sized);
    const int y_begin = 3;
    const int y_end = 9;
    for (const bool reversed : {false, true}) {
      std::vector<uint64_t> rows(static_cast<size_t>(cols) * (y_end - y_begin), 0);
      internal::CensusRowsInto(padded, options, cols, y_begin, y_end, rows.data(), reversed);
      for (int y = y_begin; y < y_end; ++y) {
        for (int x = 0; x < cols; ++x) {
          const int at = reversed ? cols - 1 - x : x;
          ASSERT_EQ(rows[static_cast<size_t>(y - y_begin) * cols + at], census->At(x, y))
              << "cols " << cols << ", row " << y << ", column " << x << ", reversed " << reversed;
        }
      }
    }
  }
}

TEST(Census, HammingDistanceCountsDifferingBits) {
  EXPECT_EQ(HammingDistance(0, 0), 0);
  EXPECT_EQ(HammingDistance(0b1011, 0b0001), 2);
  EXPECT_EQ(HammingDistance(~uint64_t{0}, 0), 64);
}

TEST(Census, HammingCostOfAShiftedImageIsZeroAtTheShift) {
  cv::Mat left(12, 40, CV_8UC1);
  cv::RNG rng(5);
  rng.fill(left, cv::RNG::UNIFORM, 0, 256);
  cv::Mat right(left.size(), CV_8UC1, cv::Scalar(0));
  left.colRange(6, 40).copyTo(right.colRange(0, 34));  // right(x) = left(x + 6)
  const auto cl = CensusTransform(left, {5, 5, 1});
  const auto cr = CensusTransform(right, {5, 5, 1});
  ASSERT_TRUE(cl.ok() && cr.ok());
  for (int x = 10; x < 30; ++x) {
    EXPECT_EQ(HammingDistance(cl->At(x, 6), cr->At(x - 6, 6)), 0) << x;
    EXPECT_GT(HammingDistance(cl->At(x, 6), cr->At(x - 5, 6)), 0) << x;
  }
}

TEST(Census, RejectsBadWindowsAndImages) {
  const cv::Mat image(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(CensusTransform(image, {9, 9, 1}).ok());  // 80 bits
  EXPECT_FALSE(CensusTransform(image, {4, 3, 1}).ok());  // even
  EXPECT_FALSE(CensusTransform(image, {1, 3, 1}).ok());  // too small
  EXPECT_FALSE(CensusTransform(cv::Mat(), {}).ok());
  const auto colour = CensusTransform(cv::Mat(10, 10, CV_8UC3), {});
  ASSERT_FALSE(colour.ok());
  EXPECT_NE(colour.error().message.find("8UC3"), std::string::npos);
}

}  // namespace
}  // namespace anthesis::vision
