#include "vision/image_checks.h"

namespace anthesis::vision {

std::string TypeName(int type) {
  static const char* kDepths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  return std::string(kDepths[CV_MAT_DEPTH(type)]) + "C" + std::to_string(CV_MAT_CN(type));
}

Status CheckImage(const cv::Mat& image, int expected_type, const std::string& what) {
  if (image.empty()) return MakeError(ErrorCode::kInvalidArgument, what + " is empty");
  if (image.dims != 2) return MakeError(ErrorCode::kInvalidArgument, what + " is not a 2D image");
  if (image.type() != expected_type) {
    return MakeError(ErrorCode::kUnsupported, what + " has type " + TypeName(image.type()) +
                                                  ", expected " + TypeName(expected_type));
  }
  return Status::Ok();
}

Status CheckSameSize(const cv::Mat& a, const cv::Mat& b, const std::string& what) {
  if (a.size() != b.size()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     what + " differ in size: " + std::to_string(a.cols) + "x" +
                         std::to_string(a.rows) + " vs " + std::to_string(b.cols) + "x" +
                         std::to_string(b.rows));
  }
  return Status::Ok();
}

}  // namespace anthesis::vision
