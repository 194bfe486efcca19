#include "vision/stereo_rectification.h"

#include <random>

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "vision/disparity.h"
#include "vision/internal/remap.h"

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

// A region of one view rectified on its own (RectifyRegionInto) holds Rectify's pixels there
// and leaves the rest of the image as it was; RectifyRegions is the merged regions remapped.
TEST(Rectification, ARegionRectifiedAloneIsTheWholeViewsRemapThere) {
  const CameraModel camera = CameraModel::PaperC();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1.0, 0.1).normalized()).toRotationMatrix();
  for (const Eigen::Vector3d& motion : {Eigen::Vector3d(30.0, 0.0, 0.0), Eigen::Vector3d(18.0, 4.0, 2.5),
                                        Eigen::Vector3d(-20.0, 1.0, 0.0)}) {
    const auto s = RectifiedStereo::FromMotion(camera, motion, motion.y() != 0.0 ? turn : Eigen::Matrix3d::Identity());
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_FALSE(s->identity());
    cv::Mat colour[2];
    cv::RNG rng(11);
    for (cv::Mat& c : colour) {
      c.create(camera.height, camera.width, CV_8UC3);
      rng.fill(c, cv::RNG::UNIFORM, 0, 256);
    }
    cv::Mat whole[2];
    ASSERT_TRUE(s->Rectify(colour[0], colour[1], whole[0], whole[1]).ok());
    cv::Mat grey_views[2];
    for (int v = 0; v < 2; ++v) cv::cvtColor(colour[v], grey_views[v], cv::COLOR_BGR2GRAY);
    cv::Mat grey_whole[2];
    ASSERT_TRUE(s->Rectify(grey_views[0], grey_views[1], grey_whole[0], grey_whole[1]).ok());
    const cv::Size size = s->image_size();
    const cv::Rect frame(cv::Point(0, 0), size);
    std::mt19937 pick(5);
    for (int trial = 0; trial < 40; ++trial) {
      std::uniform_int_distribution<int> x(-60, size.width + 20);
      std::uniform_int_distribution<int> y(-60, size.height + 20);
      std::uniform_int_distribution<int> side(1, 200);
      const cv::Rect region(x(pick), y(pick), side(pick), side(pick) / 3 + 1);
      const int view = trial % 2;
      const bool grey = trial % 4 >= 2;
      cv::Mat image = colour[view];
      cv::Mat expected = whole[view];
      if (grey) {
        image = grey_views[view];
        expected = grey_whole[view];
      }
      cv::Mat out(size, image.type(), cv::Scalar::all(7));
      ASSERT_TRUE(s->RectifyRegionInto(view == 1, image, region, out).ok());
      const cv::Rect inside = region & frame;
      for (int r = 0; r < size.height; ++r) {
        for (int c = 0; c < size.width; ++c) {
          const bool in = inside.contains(cv::Point(c, r));
          for (int k = 0; k < image.channels(); ++k) {
            const uint8_t got = out.ptr<uint8_t>(r)[c * image.channels() + k];
            const uint8_t want = in ? expected.ptr<uint8_t>(r)[c * image.channels() + k] : 7;
            ASSERT_EQ(got, want) << "trial " << trial << " at " << c << "," << r;
          }
        }
      }
    }
    // RectifyRegions: Rectify inside the merged regions, which cover every region's pixels
    // once; 0 elsewhere.
    const std::vector<cv::Rect> regions = {{-30, 10, 120, 80}, {60, 50, 90, 90}, {400, 300, 500, 60}, {300, 20, 10, 10}};
    const std::vector<cv::Rect> merged = s->MergedRegions(regions);
    for (size_t i = 0; i < merged.size(); ++i) {
      EXPECT_EQ(merged[i] & frame, merged[i]);
      for (size_t j = i + 1; j < merged.size(); ++j) EXPECT_TRUE((merged[i] & merged[j]).empty());
    }
    cv::Mat covered(size, CV_8UC1, cv::Scalar(0));
    for (const cv::Rect& m : merged) covered(m).setTo(255);
    for (const cv::Rect& r : regions) EXPECT_EQ(cv::countNonZero(covered(r & frame) == 0), 0);
    cv::Mat part[2];
    ASSERT_TRUE(s->RectifyRegions(colour[0], colour[1], regions, part[0], part[1]).ok());
    for (int view = 0; view < 2; ++view) {
      cv::Mat expected(size, CV_8UC3, cv::Scalar::all(0));
      whole[view].copyTo(expected, covered);
      EXPECT_EQ(cv::norm(part[view], expected, cv::NORM_INF), 0.0);
    }
    cv::Mat bad(size, CV_8UC1);
    EXPECT_FALSE(s->RectifyRegionInto(false, colour[0], regions[0], bad).ok());
    EXPECT_FALSE(s->RectifyRegionInto(false, cv::Mat(100, 100, CV_8UC3), regions[0], whole[0]).ok());
  }
  // An identity rig copies the region.
  const auto ideal = RectifiedStereo::FromMotion(CameraModel::Ideal(64, 48, 80.0, 32.0, 24.0), Eigen::Vector3d(20, 0, 0));
  ASSERT_TRUE(ideal.ok() && ideal->identity());
  cv::Mat image(48, 64, CV_8UC1);
  cv::randu(image, 0, 256);
  cv::Mat out(48, 64, CV_8UC1, cv::Scalar(0));
  ASSERT_TRUE(ideal->RectifyRegionInto(true, image, cv::Rect(10, 5, 20, 30), out).ok());
  EXPECT_EQ(cv::norm(out(cv::Rect(10, 5, 20, 30)), image(cv::Rect(10, 5, 20, 30)), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::countNonZero(out), cv::countNonZero(image(cv::Rect(10, 5, 20, 30))));
}

// The BGR remap kernel (AVX2 eight pixels at a time, and its portable loop) gives cv::remap's
// pixels bit for bit: random maps reaching past every border (all 1024 fractions, whole and
// partial neighbourhoods outside), the rectification's own maps, into views of a larger image.
TEST(RemapLinearBgr, IsCvRemapBitForBit) {
  cv::RNG rng(23);
  for (int trial = 0; trial < 12; ++trial) {
    const int w = 20 + rng.uniform(0, 300);
    const int h = 10 + rng.uniform(0, 200);
    cv::Mat src(h, w, CV_8UC3);
    rng.fill(src, cv::RNG::UNIFORM, 0, 256);
    if (trial % 3 == 0) src.setTo(cv::Scalar::all(255));  // the largest sums
    const cv::Size out_size(1 + rng.uniform(0, 200), 1 + rng.uniform(0, 60));
    cv::Mat fx(out_size, CV_32FC1);
    cv::Mat fy(out_size, CV_32FC1);
    if (trial % 2 == 0) {
      rng.fill(fx, cv::RNG::UNIFORM, -3.0, w + 2.0);
      rng.fill(fy, cv::RNG::UNIFORM, -3.0, h + 2.0);
    } else {  // smooth, mostly inside: the vector path
      for (int y = 0; y < out_size.height; ++y) {
        for (int x = 0; x < out_size.width; ++x) {
          fx.at<float>(y, x) = static_cast<float>(0.9 * x + 0.37 * y + 0.013 * trial - 1.5);
          fy.at<float>(y, x) = static_cast<float>(0.8 * y + 0.05 * x + 0.021 * trial - 0.5);
        }
      }
    }
    cv::Mat xy;
    cv::Mat fraction;
    cv::convertMaps(fx, fy, xy, fraction, CV_16SC2);
    cv::Mat expected;
    cv::remap(src, expected, xy, fraction, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    for (const bool vector : {true, false}) {
      cv::Mat big(out_size.height + 4, out_size.width + 9, CV_8UC3, cv::Scalar::all(77));
      cv::Mat view = big(cv::Rect(cv::Point(5, 2), out_size));
      internal::RemapLinearBgr(src, xy, fraction, view, vector);
      ASSERT_EQ(cv::norm(view, expected, cv::NORM_INF), 0.0) << "trial " << trial << (vector ? " vector" : " portable");
      cv::Mat untouched = big.clone();
      cv::Mat(out_size, CV_8UC3, cv::Scalar::all(77)).copyTo(untouched(cv::Rect(cv::Point(5, 2), out_size)));
      ASSERT_EQ(cv::countNonZero(untouched.reshape(1) != 77), 0) << "wrote outside the view";
    }
  }
  // Undistortion maps of the bench's camera (as RectifiedStereo builds them), a 640x480 view.
  {
    const CameraModel camera = CameraModel::PaperC();
    cv::Mat xy;
    cv::Mat fraction;
    const cv::Matx33d turn(1, 0, 0.01, 0, 1, 0.02, -0.01, -0.02, 1);
    cv::initUndistortRectifyMap(camera.K(), camera.DistortionMat(), turn, camera.K(), cv::Size(camera.width, camera.height),
                                CV_16SC2, xy, fraction);
    cv::Mat image(camera.height, camera.width, CV_8UC3);
    rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    cv::Mat expected;
    cv::remap(image, expected, xy, fraction, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::Mat got(xy.size(), CV_8UC3);
    internal::RemapLinearBgr(image, xy, fraction, got);
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0.0);
  }
  // Every fraction on a smooth image, every pixel inside.
  cv::Mat src(64, 96, CV_8UC3);
  rng.fill(src, cv::RNG::UNIFORM, 0, 256);
  cv::Mat fx(32, 32 * 8, CV_32FC1);
  cv::Mat fy(32, 32 * 8, CV_32FC1);
  for (int y = 0; y < fx.rows; ++y) {
    for (int x = 0; x < fx.cols; ++x) {
      fx.at<float>(y, x) = 10.0f + static_cast<float>(x / 32) + static_cast<float>(x % 32) / 32.0f;
      fy.at<float>(y, x) = 20.0f + static_cast<float>(y) / 32.0f;
    }
  }
  cv::Mat xy;
  cv::Mat fraction;
  cv::convertMaps(fx, fy, xy, fraction, CV_16SC2);
  cv::Mat expected;
  cv::remap(src, expected, xy, fraction, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::Mat got(fx.size(), CV_8UC3);
  internal::RemapLinearBgr(src, xy, fraction, got);
  EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace anthesis::vision
