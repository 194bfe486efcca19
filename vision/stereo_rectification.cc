#include "vision/stereo_rectification.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "vision/internal/remap.h"

namespace anthesis::vision {

using calibration::CameraModel;
using calibration::LensModel;

namespace {

constexpr double kPi = 3.14159265358979323846;

bool DistortionFree(const CameraModel& c) {
  for (double k : c.distortion) {
    if (k != 0.0) return false;
  }
  return true;
}

double AngleDeg(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * 180.0 / kPi;
}

// Maps for one view: rectified pixel -> source pixel of `camera`, with rect_from_camera; out as
// OpenCV's fixed-point pair (CV_16SC2 integer part, CV_16UC1 fraction).
void BuildMaps(const CameraModel& camera, const Eigen::Matrix3d& rect_from_camera, const RectifiedRig& rig,
               cv::Size size, bool mirrored, cv::Mat& map_x, cv::Mat& map_y) {
  cv::Matx33d r;
  cv::Matx33d k_new(rig.focal_px, 0, rig.cx, 0, rig.focal_px, rig.cy, 0, 0, 1);
  cv::eigen2cv(rect_from_camera, r);
  if (camera.lens == LensModel::kFisheye) {
    cv::fisheye::initUndistortRectifyMap(camera.K(), camera.DistortionMat(), r, k_new, size, CV_32FC1, map_x, map_y);
  } else {
    cv::initUndistortRectifyMap(camera.K(), camera.DistortionMat(), r, k_new, size, CV_32FC1, map_x, map_y);
  }
  if (mirrored) {
    cv::flip(map_x, map_x, 1);
    cv::flip(map_y, map_y, 1);
  }
  // Fixed-point maps (1/32 px) remap several times faster than float ones.
  cv::Mat fixed_xy;
  cv::Mat fixed_fraction;
  cv::convertMaps(map_x, map_y, fixed_xy, fixed_fraction, CV_16SC2);
  map_x = fixed_xy;
  map_y = fixed_fraction;
}

// Bilinear remap with the fixed-point maps, constant 0 border: BGR through
// internal::RemapLinearBgr (cv::remap's pixels, several times faster), anything else (and an
// in-place call, which cv::remap handles by copying) through cv::remap. `dst` may be a view
// into a larger image.
void RemapLinear(const cv::Mat& src, const cv::Mat& map_xy, const cv::Mat& map_fraction, cv::Mat& dst) {
  if (src.type() == CV_8UC3 && src.data != dst.data) {
    dst.create(map_xy.size(), CV_8UC3);
    internal::RemapLinearBgr(src, map_xy, map_fraction, dst);
  } else {
    cv::remap(src, dst, map_xy, map_fraction, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  }
}

}  // namespace

Status RectificationOptions::Validate() const {
  if (!(max_out_of_plane_deg > 0.0 && max_out_of_plane_deg < 90.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "max out-of-plane angle must be in (0, 90) degrees");
  }
  if (!(identity_tolerance_deg >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "identity tolerance must be >= 0");
  if (!(max_size_factor >= 1.0)) return MakeError(ErrorCode::kInvalidArgument, "max size factor must be >= 1");
  return Status::Ok();
}

Expected<RectifiedStereo> RectifiedStereo::Create(const CameraModel& left, const CameraModel& right,
                                                  const Rigid3& right_from_left, const RectificationOptions& options) {
  ANTHESIS_RETURN_IF_ERROR(options.Validate());
  ANTHESIS_RETURN_IF_ERROR(left.Validate());
  ANTHESIS_RETURN_IF_ERROR(right.Validate());
  if (left.width != right.width || left.height != right.height) {
    return MakeError(ErrorCode::kInvalidArgument, "left and right cameras have different image sizes");
  }
  if (!right_from_left.translation.allFinite() || !right_from_left.rotation.coeffs().allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "camera motion is not finite");
  }
  const Eigen::Matrix3d right_rot = right_from_left.RotationMatrix();
  // The right optical centre in the left camera frame.
  const Eigen::Vector3d centre = -(right_rot.transpose() * right_from_left.translation);
  const double baseline = centre.norm();
  if (!(baseline > 1e-6)) {
    return MakeError(ErrorCode::kInvalidArgument, "zero baseline: the two views share an optical centre");
  }
  const Eigen::Vector3d along = centre / baseline;
  const double out_of_plane = std::asin(std::min(1.0, std::abs(along.z()))) * 180.0 / kPi;
  if (out_of_plane > options.max_out_of_plane_deg) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "the camera moved " + std::to_string(static_cast<int>(std::lround(out_of_plane))) +
                         " degrees out of the image plane (mostly along the optical axis); stereo needs a "
                         "sideways move (limit " +
                         std::to_string(static_cast<int>(std::lround(options.max_out_of_plane_deg))) + " degrees)");
  }

  RectifiedStereo s;
  s.left_ = left;
  s.right_ = right;
  // Rectified x along the baseline, pointing to the image's right where it can (else the pair
  // is mirrored); z closest to the left optical axis; y = z x x completes a right-handed frame.
  s.mirrored_ = along.x() < 0.0;
  const Eigen::Vector3d x_axis = s.mirrored_ ? -along : along;
  Eigen::Vector3d z_axis = Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ().dot(x_axis) * x_axis;
  z_axis.normalize();
  const Eigen::Vector3d y_axis = z_axis.cross(x_axis);
  s.rect_from_left_.row(0) = x_axis.transpose();
  s.rect_from_left_.row(1) = y_axis.transpose();
  s.rect_from_left_.row(2) = z_axis.transpose();
  s.rect_from_right_ = s.rect_from_left_ * right_rot.transpose();
  s.rotation_deg_ = std::max(AngleDeg(s.rect_from_left_), AngleDeg(s.rect_from_right_));

  // One focal length (the left camera's mean); the principal point keeps every corner of
  // both undistorted images inside the rectified frame, within max_size_factor.
  const double f = 0.5 * (left.fx + left.fy);
  double min_x = 1e300, min_y = 1e300, max_x = -1e300, max_y = -1e300;
  for (int view = 0; view < 2; ++view) {
    const CameraModel& cam = view == 0 ? left : right;
    const Eigen::Matrix3d& rot = view == 0 ? s.rect_from_left_ : s.rect_from_right_;
    for (int i = 0; i <= 8; ++i) {
      for (int j = 0; j <= 8; ++j) {
        if (i != 0 && i != 8 && j != 0 && j != 8) continue;  // the border only
        const Eigen::Vector2d px(-0.5 + cam.width * i / 8.0, -0.5 + cam.height * j / 8.0);
        const Eigen::Vector3d ray = rot * cam.PixelRay(px);
        if (!(ray.z() > 1e-6)) continue;
        min_x = std::min(min_x, f * ray.x() / ray.z());
        max_x = std::max(max_x, f * ray.x() / ray.z());
        min_y = std::min(min_y, f * ray.y() / ray.z());
        max_y = std::max(max_y, f * ray.y() / ray.z());
      }
    }
  }
  const int max_w = static_cast<int>(left.width * options.max_size_factor);
  const int max_h = static_cast<int>(left.height * options.max_size_factor);
  const double span_x = std::min(max_x - min_x, static_cast<double>(max_w));
  const double span_y = std::min(max_y - min_y, static_cast<double>(max_h));
  s.size_ = cv::Size(std::max(1, static_cast<int>(std::ceil(span_x))), std::max(1, static_cast<int>(std::ceil(span_y))));
  const double mid_x = 0.5 * (min_x + max_x);
  const double mid_y = 0.5 * (min_y + max_y);
  s.rig_.focal_px = f;
  s.rig_.cx = 0.5 * (s.size_.width - 1) - mid_x;
  s.rig_.cy = 0.5 * (s.size_.height - 1) - mid_y;
  s.rig_.baseline_mm = baseline;

  const bool same_intrinsics = left.fx == right.fx && left.fy == right.fy && left.cx == right.cx && left.cy == right.cy;
  s.identity_ = !s.mirrored_ && s.rotation_deg_ <= options.identity_tolerance_deg && DistortionFree(left) &&
                DistortionFree(right) && same_intrinsics && left.fx == left.fy;
  if (s.identity_) {
    // Already rectified: keep the images and their own intrinsics.
    s.size_ = cv::Size(left.width, left.height);
    s.rig_.focal_px = left.fx;
    s.rig_.cx = left.cx;
    s.rig_.cy = left.cy;
    s.rect_from_left_.setIdentity();
    s.rect_from_right_ = right_rot.transpose();
    return s;
  }
  try {
    BuildMaps(left, s.rect_from_left_, s.rig_, s.size_, s.mirrored_, s.left_map_x_, s.left_map_y_);
    BuildMaps(right, s.rect_from_right_, s.rig_, s.size_, s.mirrored_, s.right_map_x_, s.right_map_y_);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("rectification maps failed: ") + e.what());
  }
  return s;
}

Expected<RectifiedStereo> RectifiedStereo::FromMotion(const CameraModel& camera,
                                                      const Eigen::Vector3d& motion_in_camera_mm,
                                                      const Eigen::Matrix3d& second_from_first,
                                                      const RectificationOptions& options) {
  if (!motion_in_camera_mm.allFinite() || !second_from_first.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "camera motion is not finite");
  }
  // second_from_first * (p - c) = p in the second view, with c the second optical centre.
  const Rigid3 second_from_first_pose(second_from_first, -(second_from_first * motion_in_camera_mm));
  return Create(camera, camera, second_from_first_pose, options);
}

Status RectifiedStereo::Rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rectified,
                                cv::Mat& right_rectified) const {
  if (left.empty() || right.empty()) return MakeError(ErrorCode::kInvalidArgument, "cannot rectify an empty image");
  if (left.cols != left_.width || left.rows != left_.height || right.size() != left.size()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "images are " + std::to_string(left.cols) + "x" + std::to_string(left.rows) + " / " +
                         std::to_string(right.cols) + "x" + std::to_string(right.rows) + ", the cameras " +
                         std::to_string(left_.width) + "x" + std::to_string(left_.height));
  }
  if (identity_) {
    left_rectified = left;
    right_rectified = right;
    return Status::Ok();
  }
  try {
    RemapLinear(left, left_map_x_, left_map_y_, left_rectified);
    RemapLinear(right, right_map_x_, right_map_y_, right_rectified);
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("rectification failed: ") + e.what());
  }
  return Status::Ok();
}

// Each pixel is then remapped once.
std::vector<cv::Rect> RectifiedStereo::MergedRegions(const std::vector<cv::Rect>& regions) const {
  std::vector<cv::Rect> out;
  for (const cv::Rect& r : regions) {
    const cv::Rect c = r & cv::Rect(0, 0, size_.width, size_.height);
    if (!c.empty()) out.push_back(c);
  }
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < out.size() && !merged; ++i) {
      for (size_t j = i + 1; j < out.size() && !merged; ++j) {
        if ((out[i] & out[j]).empty()) continue;
        out[i] |= out[j];
        out.erase(out.begin() + static_cast<long>(j));
        merged = true;
      }
    }
  }
  return out;
}

Status RectifiedStereo::RectifyRegionInto(bool right_view, const cv::Mat& image, const cv::Rect& region,
                                          cv::Mat& rectified) const {
  if (image.empty()) return MakeError(ErrorCode::kInvalidArgument, "cannot rectify an empty image");
  const calibration::CameraModel& camera = right_view ? right_ : left_;
  if (image.cols != camera.width || image.rows != camera.height) {
    return MakeError(ErrorCode::kInvalidArgument, "image is " + std::to_string(image.cols) + "x" +
                                                      std::to_string(image.rows) + ", the camera " +
                                                      std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  if (rectified.size() != size_ || rectified.type() != image.type()) {
    return MakeError(ErrorCode::kInvalidArgument, "the rectified image must have the rectified size and the image's type");
  }
  const cv::Rect r = region & cv::Rect(0, 0, size_.width, size_.height);
  if (r.empty()) return Status::Ok();
  try {
    cv::Mat part = rectified(r);
    if (identity_) {
      image(r).copyTo(part);
    } else {
      const cv::Mat& map_x = right_view ? right_map_x_ : left_map_x_;
      const cv::Mat& map_y = right_view ? right_map_y_ : left_map_y_;
      RemapLinear(image, map_x(r), map_y(r), part);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("rectification failed: ") + e.what());
  }
  return Status::Ok();
}

Status RectifiedStereo::RectifyRegions(const cv::Mat& left, const cv::Mat& right, const std::vector<cv::Rect>& regions,
                                       cv::Mat& left_rectified, cv::Mat& right_rectified) const {
  if (identity_) return Rectify(left, right, left_rectified, right_rectified);
  if (left.empty() || right.empty()) return MakeError(ErrorCode::kInvalidArgument, "cannot rectify an empty image");
  if (left.cols != left_.width || left.rows != left_.height || right.size() != left.size() ||
      right.type() != left.type()) {
    return Rectify(left, right, left_rectified, right_rectified);  // its error message
  }
  try {
    left_rectified.create(size_, left.type());
    right_rectified.create(size_, right.type());
    left_rectified.setTo(cv::Scalar::all(0));
    right_rectified.setTo(cv::Scalar::all(0));
    for (const cv::Rect& r : MergedRegions(regions)) {
      cv::Mat left_part = left_rectified(r);
      cv::Mat right_part = right_rectified(r);
      RemapLinear(left, left_map_x_(r), left_map_y_(r), left_part);
      RemapLinear(right, right_map_x_(r), right_map_y_(r), right_part);
    }
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("rectification failed: ") + e.what());
  }
  return Status::Ok();
}

cv::Mat RectifiedStereo::RectifyLeftMaskRegions(const cv::Mat& mask, const std::vector<cv::Rect>& regions) const {
  if (identity_ || mask.empty()) return mask;
  cv::Mat out(size_, mask.type(), cv::Scalar::all(0));
  for (const cv::Rect& r : MergedRegions(regions)) {
    cv::Mat part = out(r);
    cv::remap(mask, part, left_map_x_(r), cv::Mat(), cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  }
  return out;
}

cv::Mat RectifiedStereo::RectifyLeftMask(const cv::Mat& mask) const {
  if (identity_ || mask.empty()) return mask;
  cv::Mat out;
  cv::remap(mask, out, left_map_x_, cv::Mat(), cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  return out;
}

cv::Mat RectifiedStereo::RectifyRightMask(const cv::Mat& mask) const {
  if (identity_ || mask.empty()) return mask;
  cv::Mat out;
  cv::remap(mask, out, right_map_x_, cv::Mat(), cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  return out;
}

Eigen::Vector2d RectifiedStereo::ToRectified(const calibration::CameraModel& camera,
                                             const Eigen::Matrix3d& rect_from_camera, const Eigen::Vector2d& px) const {
  if (identity_) return px;
  const Eigen::Vector3d ray = rect_from_camera * camera.PixelRay(px);
  if (!(ray.z() > 0.0)) return {std::nan(""), std::nan("")};
  Eigen::Vector2d p(rig_.focal_px * ray.x() / ray.z() + rig_.cx, rig_.focal_px * ray.y() / ray.z() + rig_.cy);
  if (mirrored_) p.x() = size_.width - 1 - p.x();
  return p;
}

Eigen::Vector2d RectifiedStereo::LeftToRectified(const Eigen::Vector2d& left_px) const {
  return ToRectified(left_, rect_from_left_, left_px);
}

Eigen::Vector2d RectifiedStereo::RightToRectified(const Eigen::Vector2d& right_px) const {
  return ToRectified(right_, rect_from_right_, right_px);
}

Eigen::Vector2d RectifiedStereo::FromRectified(const calibration::CameraModel& camera,
                                               const Eigen::Matrix3d& rect_from_camera, Eigen::Vector2d p) const {
  if (identity_) return p;
  if (mirrored_) p.x() = size_.width - 1 - p.x();
  const Eigen::Vector3d ray = rect_from_camera.transpose() *
                              Eigen::Vector3d((p.x() - rig_.cx) / rig_.focal_px, (p.y() - rig_.cy) / rig_.focal_px, 1.0);
  if (!(ray.z() > 0.0)) return {std::nan(""), std::nan("")};
  return camera.Project(ray);
}

Eigen::Vector2d RectifiedStereo::RectifiedToLeftPixel(const Eigen::Vector2d& rectified_px) const {
  return FromRectified(left_, rect_from_left_, rectified_px);
}

Eigen::Vector2d RectifiedStereo::RectifiedToRightPixel(const Eigen::Vector2d& rectified_px) const {
  return FromRectified(right_, rect_from_right_, rectified_px);
}

Expected<Eigen::Vector3d> RectifiedStereo::RectifiedToLeft(const Eigen::Vector2d& rectified_px,
                                                           double disparity_px) const {
  Eigen::Vector2d p = rectified_px;
  if (mirrored_) p.x() = size_.width - 1 - p.x();
  auto point = TriangulateRectified(rig_, p, disparity_px);
  if (!point.ok()) return point.error();
  return Eigen::Vector3d(rect_from_left_.transpose() * *point);
}

Expected<RectifiedObservation> RectifiedStereo::LeftPointToRectified(const Eigen::Vector3d& point_in_left_mm) const {
  auto o = ProjectRectified(rig_, rect_from_left_ * point_in_left_mm);
  if (!o.ok()) return o.error();
  if (mirrored_) o->left_px.x() = size_.width - 1 - o->left_px.x();
  return o;
}

namespace internal {

namespace {

// OpenCV's bilinear weights for 8-bit images (imgwarp.cpp, initInterTab2D with fixed point):
// for the fraction (tx, ty) / 32, w = (1 - ty, ty) x (1 - tx, tx) scaled by 2^15, each
// product exact; only (0, 0) saturates (32768 -> 32767), and OpenCV's correction of the sum
// then adds the missing 1 to the (1, 1) weight. Kept as int16 pairs (w00 | w01 << 16, w10 |
// w11 << 16) for the pairwise multiply-adds.
struct BilinearTable {
  std::array<int32_t, 1024> top;
  std::array<int32_t, 1024> bottom;
  std::array<std::array<int, 4>, 1024> w;
};

const BilinearTable& Table() {
  static const BilinearTable table = [] {
    BilinearTable t{};
    for (int ty = 0; ty < 32; ++ty) {
      for (int tx = 0; tx < 32; ++tx) {
        std::array<int, 4>& w = t.w[static_cast<size_t>(ty * 32 + tx)];
        w = {(32 - ty) * (32 - tx) * 32, (32 - ty) * tx * 32, ty * (32 - tx) * 32, ty * tx * 32};
        if (w[0] == 32768) w = {32767, 0, 0, 1};
        const size_t i = static_cast<size_t>(ty * 32 + tx);
        t.top[i] = static_cast<int32_t>(static_cast<uint32_t>(w[0]) | (static_cast<uint32_t>(w[1]) << 16));
        t.bottom[i] = static_cast<int32_t>(static_cast<uint32_t>(w[2]) | (static_cast<uint32_t>(w[3]) << 16));
      }
    }
    return t;
  }();
  return table;
}

// One pixel: the weighted sum of the 2x2 neighbours, 0 for those outside the image (OpenCV's
// BORDER_CONSTANT; a pixel with all four outside is its border value 0, the same sum), rounded.
inline void RemapPixelBgr(const cv::Mat& src, int x, int y, const std::array<int, 4>& w, uint8_t* d) {
  int acc[3] = {1 << 14, 1 << 14, 1 << 14};
  for (int j = 0; j < 2; ++j) {
    if (static_cast<unsigned>(y + j) >= static_cast<unsigned>(src.rows)) continue;
    const uint8_t* row = src.ptr<uint8_t>(y + j);
    for (int i = 0; i < 2; ++i) {
      if (static_cast<unsigned>(x + i) >= static_cast<unsigned>(src.cols)) continue;
      const uint8_t* p = row + 3 * (x + i);
      const int wk = w[static_cast<size_t>(2 * j + i)];
      for (int c = 0; c < 3; ++c) acc[c] += p[c] * wk;
    }
  }
  for (int c = 0; c < 3; ++c) d[c] = static_cast<uint8_t>(std::min(acc[c] >> 15, 255));
}

#if defined(__AVX2__)
// Eight pixels whose neighbours lie inside (0 <= x < cols - 2, 0 <= y < rows - 1: each 4-byte
// gather stays in its row). Returns false, writing nothing, when one does not.
inline bool RemapEightBgr(const cv::Mat& src, const short* xy, const uint16_t* fraction, const BilinearTable& t,
                          uint8_t* d) {
  const __m256i both = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(xy));
  const __m256i x = _mm256_srai_epi32(_mm256_slli_epi32(both, 16), 16);
  const __m256i y = _mm256_srai_epi32(both, 16);
  const __m256i minus1 = _mm256_set1_epi32(-1);
  const __m256i inside = _mm256_and_si256(
      _mm256_and_si256(_mm256_cmpgt_epi32(x, minus1), _mm256_cmpgt_epi32(_mm256_set1_epi32(src.cols - 2), x)),
      _mm256_and_si256(_mm256_cmpgt_epi32(y, minus1), _mm256_cmpgt_epi32(_mm256_set1_epi32(src.rows - 1), y)));
  if (_mm256_movemask_epi8(inside) != -1) return false;
  const int step = static_cast<int>(src.step[0]);
  const __m256i offset = _mm256_add_epi32(_mm256_mullo_epi32(y, _mm256_set1_epi32(step)),
                                          _mm256_add_epi32(x, _mm256_add_epi32(x, x)));
  const uint8_t* base = src.ptr<uint8_t>();
  const __m256i p00 = _mm256_i32gather_epi32(reinterpret_cast<const int*>(base), offset, 1);
  const __m256i p01 = _mm256_i32gather_epi32(reinterpret_cast<const int*>(base + 3), offset, 1);
  const __m256i p10 = _mm256_i32gather_epi32(reinterpret_cast<const int*>(base + step), offset, 1);
  const __m256i p11 = _mm256_i32gather_epi32(reinterpret_cast<const int*>(base + step + 3), offset, 1);
  const __m256i index = _mm256_and_si256(
      _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(fraction))), _mm256_set1_epi32(1023));
  const __m256i w_top = _mm256_i32gather_epi32(t.top.data(), index, 4);
  const __m256i w_bottom = _mm256_i32gather_epi32(t.bottom.data(), index, 4);
  const __m256i byte = _mm256_set1_epi32(0xFF);
  const __m256i half = _mm256_set1_epi32(1 << 14);
  __m256i out = _mm256_setzero_si256();
  for (int c = 0; c < 3; ++c) {
    const __m128i shift = _mm_cvtsi32_si128(8 * c);
    // (left, right) neighbours of one row as the low and high int16 of each lane.
    const __m256i top = _mm256_or_si256(_mm256_and_si256(_mm256_srl_epi32(p00, shift), byte),
                                        _mm256_slli_epi32(_mm256_and_si256(_mm256_srl_epi32(p01, shift), byte), 16));
    const __m256i bottom = _mm256_or_si256(_mm256_and_si256(_mm256_srl_epi32(p10, shift), byte),
                                           _mm256_slli_epi32(_mm256_and_si256(_mm256_srl_epi32(p11, shift), byte), 16));
    const __m256i sum = _mm256_add_epi32(_mm256_add_epi32(_mm256_madd_epi16(top, w_top), _mm256_madd_epi16(bottom, w_bottom)),
                                         half);
    out = _mm256_or_si256(out, _mm256_sll_epi32(_mm256_srli_epi32(sum, 15), shift));
  }
  // Three bytes a lane, packed: 12 bytes from each 128-bit half.
  const __m256i pack = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1,  //
                                        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  const __m256i packed = _mm256_shuffle_epi8(out, pack);
  alignas(32) uint8_t bytes[32];
  _mm256_store_si256(reinterpret_cast<__m256i*>(bytes), packed);
  std::memcpy(d, bytes, 12);
  std::memcpy(d + 12, bytes + 16, 12);
  return true;
}
#endif

}  // namespace

void RemapLinearBgr(const cv::Mat& src, const cv::Mat& map_xy, const cv::Mat& map_fraction, cv::Mat& dst,
                    bool vector) {
  CV_Assert(src.type() == CV_8UC3 && map_xy.type() == CV_16SC2 && map_fraction.type() == CV_16UC1 &&
            map_xy.size() == map_fraction.size() && dst.type() == CV_8UC3 && dst.size() == map_xy.size());
  const BilinearTable& t = Table();
  for (int r = 0; r < dst.rows; ++r) {
    const short* xy = map_xy.ptr<short>(r);
    const uint16_t* fraction = map_fraction.ptr<uint16_t>(r);
    uint8_t* d = dst.ptr<uint8_t>(r);
    int c = 0;
#if defined(__AVX2__)
    if (vector) {
      for (; c + 8 <= dst.cols; c += 8) {
        if (RemapEightBgr(src, xy + 2 * c, fraction + c, t, d + 3 * c)) continue;
        for (int k = c; k < c + 8; ++k) {
          RemapPixelBgr(src, xy[2 * k], xy[2 * k + 1], t.w[fraction[k] & 1023u], d + 3 * k);
        }
      }
    }
#else
    (void)vector;
#endif
    for (; c < dst.cols; ++c) RemapPixelBgr(src, xy[2 * c], xy[2 * c + 1], t.w[fraction[c] & 1023u], d + 3 * c);
  }
}

}  // namespace internal

}  // namespace anthesis::vision
