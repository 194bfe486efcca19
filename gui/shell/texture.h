// An OpenGL texture holding an OpenCV image, for ImGui::Image. Upload on the UI thread only.
#pragma once

#include <opencv2/core.hpp>

namespace anthesis::gui {

class Texture {
 public:
  Texture() = default;
  ~Texture();
  Texture(const Texture&) = delete;
  Texture& operator=(const Texture&) = delete;

  // Uploads a CV_8UC3 BGR, CV_8UC1 grey or CV_8UC4 BGRA image (reallocating on size change).
  void Upload(const cv::Mat& image);
  bool valid() const { return id_ != 0 && width_ > 0; }
  unsigned int id() const { return id_; }
  int width() const { return width_; }
  int height() const { return height_; }
  void* imgui_id() const;

 private:
  unsigned int id_ = 0;
  int width_ = 0;
  int height_ = 0;
};

}  // namespace anthesis::gui
