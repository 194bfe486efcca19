#include "vision/detection_matching.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/vision/synthetic_flowers.h"

namespace anthesis::vision {
namespace {

TEST(MatchDetections, PairsEachDetectionWithItsInstanceOneToOne) {
  testing::SyntheticFlower a;
  a.centre = {70, 60};
  a.pistil_offset = {3, 0};
  testing::SyntheticFlower b;
  b.centre = {200, 120};
  b.pistil_offset = {0, 3};
  const cv::Mat img = testing::DrawScene({280, 180}, {a, b}, false);
  // Truth: flower a = label 7, b = label 3, and a third flower (label 9) nobody detects.
  cv::Mat truth = cv::Mat::zeros(img.size(), CV_16UC1);
  testing::FillEllipse(truth, a.centre, a.semi_major, a.semi_minor, 0, cv::Scalar(7));
  testing::FillEllipse(truth, b.centre, b.semi_major, b.semi_minor, 0, cv::Scalar(3));
  cv::rectangle(truth, cv::Rect(250, 5, 20, 20), cv::Scalar(9), cv::FILLED);
  const auto detections = DetectFlowers(img, DetectorOptions{});
  ASSERT_TRUE(detections.ok());
  ASSERT_EQ(detections->flowers.size(), 2u);
  const auto m = MatchDetections(*detections, truth);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->matches.size(), 2u);
  for (const auto& match : m->matches) {
    const auto& f = detections->flowers[match.detection_index];
    EXPECT_EQ(match.truth_label, f.ellipse.centre.x < 140 ? 7 : 3);
    EXPECT_GT(match.iou, 0.9);
  }
  EXPECT_TRUE(m->unmatched_detections.empty());
  ASSERT_EQ(m->unmatched_truth_labels.size(), 1u);
  EXPECT_EQ(m->unmatched_truth_labels[0], 9);
  EXPECT_FALSE(MatchDetections(*detections, cv::Mat(img.size(), CV_8UC1)).ok());
  EXPECT_FALSE(MatchDetections(*detections, truth, 0.0).ok());
}

}  // namespace
}  // namespace anthesis::vision
