#include "vision/stereo_rectification.h"

#include <random>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "vision/disparity.h"

namespace anthesis::vision {
namespace {

using calibration::CameraModel;

// Picture of a textured plane z = depth (world = the first view's camera frame) seen by
// `camera` with pose camera_from_world. The texture covers 1 px per 0.25 mm.
cv::Mat RenderPlane(const CameraModel& camera, const Rigid3& camera_from_world, double depth_mm,
                    const cv::Mat& texture) {
  const Rigid3 world_from_camera = camera_from_world.Inverse();
  const Eigen::Vector3d centre = world_from_camera.translation;
  cv::Mat map_x(camera.height, camera.width, CV_32FC1);
  cv::Mat map_y(camera.height, camera.width, CV_32FC1);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray = world_from_camera.rotation * camera.PixelRay(Eigen::Vector2d(u, v));
      const double t = (depth_mm - centre.z()) / ray.z();
      const Eigen::Vector3d hit = centre + t * ray;
      map_x.at<float>(v, u) = static_cast<float>(hit.x() * 4.0 + texture.cols / 2.0);
      map_y.at<float>(v, u) = static_cast<float>(hit.y() * 4.0 + texture.rows / 2.0);
    }
  }
  cv::Mat image;
  cv::remap(texture, image, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return image;
}

cv::Mat Texture() {
  cv::Mat noise(1200, 1600, CV_32F);
  cv::RNG rng(4);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3.0);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  cv::Mat out;
  noise.convertTo(out, CV_8U);
  return out;
}

// Points seen by both views map to one rectified row and triangulate back to themselves.
void ExpectRowsAlignAndPointsRoundTrip(const RectifiedStereo& s, const CameraModel& camera, const Rigid3& second) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-60.0, 60.0);
  std::uniform_real_distribution<double> z(200.0, 370.0);
  int checked = 0;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p(xy(rng), xy(rng), z(rng));
    const Eigen::Vector2d l = camera.Project(p);
    const Eigen::Vector2d r = camera.Project(second * p);
    if (!camera.InImage(l, 5) || !camera.InImage(r, 5)) continue;
    ++checked;
    const Eigen::Vector2d lr = s.LeftToRectified(l);
    const Eigen::Vector2d rr = s.RightToRectified(r);
    EXPECT_NEAR(lr.y(), rr.y(), 1e-4);
    // And back to the original pixels.
    EXPECT_LT((s.RectifiedToLeftPixel(lr) - l).norm(), 1e-3);
    EXPECT_LT((s.RectifiedToRightPixel(rr) - r).norm(), 1e-3);
    const double d = lr.x() - rr.x();
    ASSERT_GT(d, 0.0);
    const auto back = s.RectifiedToLeft(lr, d);
    ASSERT_TRUE(back.ok());
    EXPECT_LT((*back - p).norm(), 1e-3);
    const auto seen = s.LeftPointToRectified(p);
    ASSERT_TRUE(seen.ok());
    EXPECT_LT((seen->left_px - lr).norm(), 1e-4);
    EXPECT_NEAR(seen->disparity_px, d, 1e-4);
  }
  EXPECT_GT(checked, 100);
}

// Rectifies rendered views of a plane at 300 mm and checks the depth from SGM disparity.
void ExpectPlaneDepth(const CameraModel& camera, const Eigen::Vector3d& motion, const Eigen::Matrix3d& turn) {
  const auto s = RectifiedStereo::FromMotion(camera, motion, turn);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const Rigid3 second(turn, -(turn * motion));
  const cv::Mat texture = Texture();
  const cv::Mat left = RenderPlane(camera, Rigid3(), 300.0, texture);
  const cv::Mat right = RenderPlane(camera, second, 300.0, texture);
  cv::Mat left_rect;
  cv::Mat right_rect;
  ASSERT_TRUE(s->Rectify(left, right, left_rect, right_rect).ok());
  DisparityOptions options;
  options.max_disparity = 127;
  const auto d = ComputeDisparity(left_rect, right_rect, options);
  ASSERT_TRUE(d.ok()) << d.error().message;
  // Depth at pixels around the left image centre.
  std::vector<double> errors;
  for (int v = 200; v <= 280; v += 10) {
    for (int u = 280; u <= 360; u += 10) {
      const Eigen::Vector2d r = s->LeftToRectified(Eigen::Vector2d(u, v));
      const float disparity = d->disparity.at<float>(static_cast<int>(std::lround(r.y())), static_cast<int>(std::lround(r.x())));
      ASSERT_TRUE(std::isfinite(disparity)) << u << "," << v;
      const auto p = s->RectifiedToLeft(r, disparity);
      ASSERT_TRUE(p.ok());
      errors.push_back(std::abs(p->z() - 300.0));
    }
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 1.0);  // median depth error under 1 mm at 300 mm
  EXPECT_LT(errors.back(), 4.0);
}

TEST(Rectification, PureXMotionOfAnIdealCameraNeedsNoRemapping) {
  const CameraModel camera = CameraModel::Ideal(640, 480, 800.0, 320.0, 240.0);
  const auto s = RectifiedStereo::FromMotion(camera, Eigen::Vector3d(20.0, 0, 0));
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->identity());
  EXPECT_FALSE(s->mirrored());
  EXPECT_DOUBLE_EQ(s->rig().baseline_mm, 20.0);
  EXPECT_DOUBLE_EQ(s->rig().focal_px, 800.0);
  EXPECT_EQ(s->LeftToRectified(Eigen::Vector2d(12.5, 40.0)), Eigen::Vector2d(12.5, 40.0));
  const auto p = s->RectifiedToLeft(Eigen::Vector2d(420.0, 240.0), 40.0);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->z(), 800.0 * 20.0 / 40.0, 1e-9);
  EXPECT_NEAR(p->x(), 100.0 * 20.0 / 40.0, 1e-9);
}

TEST(Rectification, GeneralMotionWithDistortionAlignsRows) {
  const CameraModel camera = CameraModel::PaperC();
  const Eigen::Vector3d motion(18.0, 4.0, 2.5);
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1.0, 0.1).normalized()).toRotationMatrix();
  const auto s = RectifiedStereo::FromMotion(camera, motion, turn);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE(s->identity());
  EXPECT_FALSE(s->mirrored());
  EXPECT_NEAR(s->rig().baseline_mm, motion.norm(), 1e-9);
  ExpectRowsAlignAndPointsRoundTrip(*s, camera, Rigid3(turn, -(turn * motion)));
}

TEST(Rectification, LeftwardMotionIsMirroredAndStillPositive) {
  const CameraModel camera = CameraModel::PaperC();
  const Eigen::Vector3d motion(-20.0, 1.0, 0.0);
  const auto s = RectifiedStereo::FromMotion(camera, motion);
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->mirrored());
  ExpectRowsAlignAndPointsRoundTrip(*s, camera, Rigid3(Eigen::Matrix3d::Identity(), -motion));
}

TEST(Rectification, VerticalMotionTurnsThePair) {
  const CameraModel camera = CameraModel::PaperC();
  const Eigen::Vector3d motion(0.0, 20.0, 0.0);
  const auto s = RectifiedStereo::FromMotion(camera, motion);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->rotation_deg(), 90.0, 1e-6);
  ExpectRowsAlignAndPointsRoundTrip(*s, camera, Rigid3(Eigen::Matrix3d::Identity(), -motion));
}

TEST(Rectification, RenderedPlaneDepthAfterGeneralMotion) {
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.015, Eigen::Vector3d(0.2, 1.0, 0.3).normalized()).toRotationMatrix();
  ExpectPlaneDepth(CameraModel::PaperC(), Eigen::Vector3d(20.0, 5.0, 3.0), turn);
}

TEST(Rectification, RenderedPlaneDepthAfterLeftwardAndVerticalMotion) {
  ExpectPlaneDepth(CameraModel::PaperC(), Eigen::Vector3d(-20.0, 0.0, 0.0), Eigen::Matrix3d::Identity());
  ExpectPlaneDepth(CameraModel::PaperC(), Eigen::Vector3d(2.0, 20.0, 0.0), Eigen::Matrix3d::Identity());
}

TEST(Rectification, RejectsForwardAndZeroMotion) {
  const CameraModel camera = CameraModel::PaperC();
  const auto forward = RectifiedStereo::FromMotion(camera, Eigen::Vector3d(3.0, 0.0, 30.0));
  ASSERT_FALSE(forward.ok());
  EXPECT_NE(forward.error().message.find("optical axis"), std::string::npos);
  const auto zero = RectifiedStereo::FromMotion(camera, Eigen::Vector3d::Zero());
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().message.find("zero baseline"), std::string::npos);
  EXPECT_FALSE(RectifiedStereo::FromMotion(camera, Eigen::Vector3d(std::nan(""), 0, 0)).ok());
  CameraModel other = camera;
  other.width = 320;
  EXPECT_FALSE(RectifiedStereo::Create(camera, other, Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-20, 0, 0))).ok());
  const auto s = RectifiedStereo::FromMotion(camera, Eigen::Vector3d(20, 0, 0));
  ASSERT_TRUE(s.ok());
  cv::Mat a, b;
  EXPECT_FALSE(s->Rectify(cv::Mat(100, 100, CV_8UC1), cv::Mat(100, 100, CV_8UC1), a, b).ok());
}

}  // namespace
}  // namespace anthesis::vision
