#include "calibration/camera_file.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string_view>

#include <opencv2/calib3d.hpp>
#include <yaml-cpp/yaml.h>

namespace anthesis::calibration {

namespace fs = std::filesystem;

const char* CalibrationFileFormatName(CalibrationFileFormat format) {
  return format == CalibrationFileFormat::kRos ? "ros" : "opencv";
}

Expected<CalibrationFileFormat> ParseCalibrationFileFormat(const std::string& name) {
  if (name == "opencv") return CalibrationFileFormat::kOpenCv;
  if (name == "ros") return CalibrationFileFormat::kRos;
  return MakeError(ErrorCode::kInvalidArgument, "unknown calibration file format '" + name + "' (use opencv or ros)");
}

namespace {

Error ParseError(const fs::path& path, const std::string& what) {
  // Appended piecewise: "literal" + std::string&& trips GCC 12's -Wrestrict (bug 105651).
  std::string message = "'";
  message.append(path.string()).append("': ").append(what);
  return MakeError(ErrorCode::kParseError, message);
}

// OpenCV exception text is several lines; keep the part that says what went wrong.
std::string FirstLine(const std::string& text) {
  std::string_view line(text);
  line = line.substr(0, line.find('\n'));
  // "OpenCV(4.6.0) file.cpp:692: error: (-5:Bad argument) What went wrong in function 'open'"
  const size_t error = line.find("error: (");
  if (error != std::string_view::npos) {
    const size_t close = line.find(") ", error);
    if (close != std::string_view::npos) line.remove_prefix(close + 2);
  }
  const size_t in_function = line.find(" in function ");
  if (in_function != std::string_view::npos) line = line.substr(0, in_function);
  return std::string(line);
}

bool AllFinite(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

// Lens model and coefficients from a distortion vector and the flags a file may carry.
Expected<std::pair<LensModel, std::vector<double>>> LensFromCoefficients(std::vector<double> d, std::optional<LensModel> lens,
                                                                        const std::string& what) {
  if (!AllFinite(d)) return MakeError(ErrorCode::kParseError, what + " has a NaN or infinite coefficient");
  if (lens == LensModel::kFisheye) {
    if (d.size() != 4) {
      return MakeError(ErrorCode::kParseError, what + " has " + std::to_string(d.size()) + " coefficients; a fisheye lens has 4");
    }
    return std::make_pair(LensModel::kFisheye, d);
  }
  if (d.size() == 12 || d.size() == 14) {
    // Thin-prism and tilt terms: accepted only when unused.
    if (std::any_of(d.begin() + 8, d.end(), [](double v) { return v != 0.0; })) {
      return MakeError(ErrorCode::kUnsupported, what + " uses thin-prism or tilted-sensor terms, which are not supported");
    }
    d.resize(8);
    if (!lens) lens = LensModel::kPinhole8;
  }
  if (d.size() == 4) d.push_back(0.0);  // k1 k2 p1 p2: k3 = 0
  if (d.size() == 5 && lens != LensModel::kPinhole8) return std::make_pair(LensModel::kPinhole5, d);
  if (d.size() == 8 && lens != LensModel::kPinhole5) return std::make_pair(LensModel::kPinhole8, d);
  return MakeError(ErrorCode::kParseError, what + " has " + std::to_string(d.size()) + " coefficients" +
                                               (lens ? std::string(" for lens model ") + LensModelName(*lens) : std::string()) +
                                               " (expected 4, 5, 8, 12 or 14)");
}

Expected<CameraModel> CameraFromMatrices(const cv::Matx33d& k, const std::vector<double>& d, std::optional<LensModel> lens,
                                         int width, int height, const std::string& what) {
  for (int i = 0; i < 9; ++i) {
    if (!std::isfinite(k.val[i])) return MakeError(ErrorCode::kParseError, what + " camera matrix has a NaN or infinite entry");
  }
  if (k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 || std::abs(k(2, 2) - 1.0) > 1e-9) {
    return MakeError(ErrorCode::kParseError, what + " camera matrix is not of the form [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  if (std::abs(k(0, 1)) > 1e-9 * std::abs(k(0, 0))) {
    return MakeError(ErrorCode::kUnsupported, what + " camera matrix has a skew term, which is not supported");
  }
  auto lens_and_d = LensFromCoefficients(d, lens, what + " distortion");
  if (!lens_and_d.ok()) return lens_and_d.error();
  CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = k(0, 0);
  camera.fy = k(1, 1);
  camera.cx = k(0, 2);
  camera.cy = k(1, 2);
  camera.lens = lens_and_d->first;
  camera.distortion = lens_and_d->second;
  return camera;
}

Status CheckCamera(const CameraModel& camera, bool size_known, const std::string& what) {
  if (!(camera.fx > 0) || !(camera.fy > 0)) return MakeError(ErrorCode::kParseError, what + " focal lengths must be positive");
  if (static_cast<int>(camera.distortion.size()) != DistortionCount(camera.lens) || !AllFinite(camera.distortion)) {
    return MakeError(ErrorCode::kParseError, what + " distortion does not match its lens model");
  }
  if (!std::isfinite(camera.cx) || !std::isfinite(camera.cy)) return MakeError(ErrorCode::kParseError, what + " principal point is not finite");
  if (size_known) {
    if (camera.width <= 0 || camera.height <= 0 || camera.width > 100000 || camera.height > 100000) {
      return MakeError(ErrorCode::kParseError, what + " image size " + std::to_string(camera.width) + "x" +
                                                   std::to_string(camera.height) + " is not valid");
    }
    if (camera.cx < 0 || camera.cy < 0 || camera.cx > camera.width || camera.cy > camera.height) {
      return MakeError(ErrorCode::kParseError, what + " principal point lies outside its " + std::to_string(camera.width) + "x" +
                                                   std::to_string(camera.height) + " image: inconsistent file");
    }
  }
  return Status::Ok();
}

Status CheckRotation(const Eigen::Matrix3d& r, const std::string& what) {
  if (!r.allFinite()) return MakeError(ErrorCode::kParseError, what + " has a NaN or infinite entry");
  const double orthogonality = (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > 1e-4 || r.determinant() < 0) {
    return MakeError(ErrorCode::kParseError, what + " is not a rotation matrix (R R^T != I or det < 0)");
  }
  return Status::Ok();
}

Eigen::Matrix3d ToEigen(const cv::Mat& m) {
  Eigen::Matrix3d out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out(i, j) = m.at<double>(i, j);
  }
  return out;
}

cv::Mat ToMat(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.at<double>(i, j) = m(i, j);
  }
  return out;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// ---------------------------------------------------------------------------------------
// OpenCV FileStorage.

struct CvReader {
  const cv::FileStorage& fs;
  const fs::path& path;

  cv::FileNode Find(std::initializer_list<const char*> keys) const {
    for (const char* key : keys) {
      cv::FileNode node = fs[key];
      if (!node.empty() && !node.isNone()) return node;
    }
    return {};
  }

  // A matrix node of the given shape (rows or cols -1: any), as CV_64F.
  Expected<cv::Mat> Mat(const cv::FileNode& node, const std::string& key, int rows, int cols) const {
    cv::Mat m;
    try {
      if (node.isSeq()) {
        std::vector<double> values;
        node >> values;
        m = cv::Mat(values, true).reshape(1, 1);
      } else {
        node >> m;
      }
    } catch (const cv::Exception& e) {
      return ParseError(path, key + " is not a matrix: " + FirstLine(e.what()));
    }
    if (m.empty()) return ParseError(path, key + " is not a matrix");
    m.convertTo(m, CV_64F);
    if (rows > 0 && cols > 0 && m.total() == static_cast<size_t>(rows * cols)) m = m.reshape(1, rows);
    if ((rows > 0 && m.rows != rows) || (cols > 0 && m.cols != cols)) {
      return ParseError(path, key + " is " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + ", expected " +
                                  (rows > 0 ? std::to_string(rows) : "N") + "x" + (cols > 0 ? std::to_string(cols) : "N"));
    }
    if (!cv::checkRange(m)) return ParseError(path, key + " has a NaN or infinite entry");
    return m;
  }

  Expected<std::vector<double>> Vector(const cv::FileNode& node, const std::string& key) const {
    auto m = Mat(node, key, -1, -1);
    if (!m.ok()) return m.error();
    if (m->rows != 1 && m->cols != 1) return ParseError(path, key + " must be a row or column vector");
    cv::Mat flat = m->reshape(1, 1);
    return std::vector<double>(flat.begin<double>(), flat.end<double>());
  }

  Expected<double> Number(const cv::FileNode& node, const std::string& key) const {
    if (!node.isInt() && !node.isReal()) return ParseError(path, key + " is not a number");
    const double v = static_cast<double>(node);
    if (!std::isfinite(v)) return ParseError(path, key + " is NaN or infinite");
    return v;
  }
};

Expected<std::optional<LensModel>> CvLens(const CvReader& in) {
  cv::FileNode node = in.Find({"lens_model", "distortion_model"});
  if (!node.empty()) {
    if (!node.isString()) return ParseError(in.path, "lens_model is not a string");
    std::string name = Lower(static_cast<std::string>(node));
    if (name == "fisheye" || name == "equidistant" || name == "kannala_brandt") return std::optional<LensModel>(LensModel::kFisheye);
    auto lens = ParseLensModel(name);
    if (!lens.ok()) return ParseError(in.path, lens.error().message);
    return std::optional<LensModel>(*lens);
  }
  node = in.Find({"fisheye_model", "fisheye"});
  if (!node.empty() && (node.isInt() || node.isReal()) && static_cast<int>(node) != 0) {
    return std::optional<LensModel>(LensModel::kFisheye);
  }
  return std::optional<LensModel>();
}

// `text`, when given, is the file's YAML content to read instead of the file (OpenCV needs a
// %YAML:1.0 header that hand-written files often lack).
Expected<CalibrationFile> ReadOpenCv(const fs::path& path, const std::string* text = nullptr) {
  cv::FileStorage storage;
  try {
    const bool opened = text ? storage.open(*text, cv::FileStorage::READ | cv::FileStorage::MEMORY)
                             : storage.open(path.string(), cv::FileStorage::READ);
    if (!opened) return ParseError(path, "not a readable OpenCV FileStorage file");
  } catch (const cv::Exception& e) {
    return ParseError(path, "not a valid OpenCV FileStorage file: " + FirstLine(e.what()));
  }
  const CvReader in{storage, path};
  CalibrationFile file;
  file.format = CalibrationFileFormat::kOpenCv;
  auto lens = CvLens(in);
  if (!lens.ok()) return lens.error();

  // Image size: image_width/image_height (samples), image_Width (old tutorial),
  // cameraResolution [w, h] (interactive-calibration).
  int width = 0;
  int height = 0;
  {
    const cv::FileNode w = in.Find({"image_width", "image_Width", "imageWidth"});
    const cv::FileNode h = in.Find({"image_height", "image_Height", "imageHeight"});
    const cv::FileNode resolution = in.Find({"cameraResolution", "image_size", "imageSize"});
    if (!w.empty() || !h.empty()) {
      if (w.empty() || h.empty()) return ParseError(path, "has only one of image_width and image_height");
      auto wv = in.Number(w, "image_width");
      auto hv = in.Number(h, "image_height");
      if (!wv.ok()) return wv.error();
      if (!hv.ok()) return hv.error();
      width = static_cast<int>(*wv);
      height = static_cast<int>(*hv);
      if (width != *wv || height != *hv) return ParseError(path, "image size must be whole pixels");
    } else if (!resolution.empty()) {
      auto v = in.Vector(resolution, "cameraResolution");
      if (!v.ok()) return v.error();
      if (v->size() != 2) return ParseError(path, "cameraResolution must hold [width, height]");
      width = static_cast<int>((*v)[0]);
      height = static_cast<int>((*v)[1]);
    }
  }
  file.image_size_known = width != 0 || height != 0;

  const cv::FileNode mono_k = in.Find({"camera_matrix", "cameraMatrix", "Camera_Matrix", "K"});
  const cv::FileNode m1 = in.Find({"M1"});
  const cv::FileNode r_node = in.Find({"R"});
  const cv::FileNode t_node = in.Find({"T"});
  const auto read_camera = [&](const cv::FileNode& k_node, const char* k_key, std::initializer_list<const char*> d_keys,
                               const std::string& what) -> Expected<CameraModel> {
    auto k = in.Mat(k_node, k_key, 3, 3);
    if (!k.ok()) return k.error();
    const cv::FileNode d_node = in.Find(d_keys);
    if (d_node.empty()) return ParseError(path, "has " + std::string(k_key) + " but no distortion coefficients (" + *d_keys.begin() + ")");
    auto d = in.Vector(d_node, *d_keys.begin());
    if (!d.ok()) return d.error();
    auto camera = CameraFromMatrices(cv::Matx33d(*k), *d, *lens, width, height, what);
    if (!camera.ok()) return ParseError(path, camera.error().message);
    return camera;
  };
  if (!mono_k.empty()) {
    auto camera = read_camera(mono_k, "camera_matrix",
                              {"distortion_coefficients", "dist_coeffs", "Distortion_Coefficients", "distCoeffs", "D"}, "the");
    if (!camera.ok()) return camera.error();
    file.camera = *camera;
    file.layout = "opencv camera_matrix / distortion_coefficients";
    const cv::FileNode k_sd = in.Find({"camera_matrix_std_dev", "cameraMatrix_std_dev"});
    const cv::FileNode d_sd = in.Find({"distortion_coefficients_std_dev", "dist_coeffs_std_dev"});
    if (!k_sd.empty() && !d_sd.empty()) {
      auto a = in.Vector(k_sd, "camera_matrix_std_dev");
      auto b = in.Vector(d_sd, "distortion_coefficients_std_dev");
      if (a.ok() && b.ok() && a->size() == 4) {
        file.camera_std_dev = *a;
        file.camera_std_dev.insert(file.camera_std_dev.end(), b->begin(), b->end());
      }
    }
  } else if (!m1.empty()) {
    auto left = read_camera(m1, "M1", {"D1"}, "the left (M1, D1)");
    if (!left.ok()) return left.error();
    const cv::FileNode m2 = in.Find({"M2"});
    if (m2.empty()) return ParseError(path, "has M1 but no M2: a stereo file needs both cameras");
    auto right = read_camera(m2, "M2", {"D2"}, "the right (M2, D2)");
    if (!right.ok()) return right.error();
    file.camera = *left;
    file.right = *right;
    file.layout = "opencv stereo (M1 D1 M2 D2)";
  }
  if (!r_node.empty() || !t_node.empty()) {
    if (r_node.empty() || t_node.empty()) return ParseError(path, "has only one of the stereo extrinsics R and T");
    auto r = in.Mat(r_node, "R", -1, -1);
    if (!r.ok()) return r.error();
    cv::Mat rotation = *r;
    if (rotation.total() == 3) {
      cv::Rodrigues(rotation.reshape(1, 3), rotation);  // a rotation vector
    } else if (rotation.rows != 3 || rotation.cols != 3) {
      return ParseError(path, "R must be a 3x3 rotation matrix or a rotation vector");
    }
    ANTHESIS_RETURN_IF_ERROR(CheckRotation(ToEigen(rotation), "'" + path.string() + "': R"));
    auto t = in.Vector(t_node, "T");
    if (!t.ok()) return t.error();
    if (t->size() != 3) return ParseError(path, "T must have 3 entries");
    const Eigen::Vector3d tv((*t)[0], (*t)[1], (*t)[2]);
    if (tv.norm() <= 0) return ParseError(path, "T is zero: the two cameras cannot be at the same place");
    file.right_from_left = Rigid3(ToEigen(rotation), tv);
    if (file.layout.empty()) {
      file.layout = "opencv stereo extrinsics (R T)";
    } else {
      file.layout += " + extrinsics (R T)";
    }
    const cv::FileNode r1 = in.Find({"R1"});
    if (!r1.empty()) {
      Rectification rect;
      auto a = in.Mat(r1, "R1", 3, 3);
      auto b = in.Mat(in.Find({"R2"}), "R2", 3, 3);
      auto c = in.Mat(in.Find({"P1"}), "P1", 3, 4);
      auto d = in.Mat(in.Find({"P2"}), "P2", 3, 4);
      if (!a.ok()) return a.error();
      if (!b.ok()) return b.error();
      if (!c.ok()) return c.error();
      if (!d.ok()) return d.error();
      // Rectifying rotations are checked like R, so a file we accept always converts to a
      // ROS camera_info we can read back.
      ANTHESIS_RETURN_IF_ERROR(CheckRotation(ToEigen(*a), "'" + path.string() + "': R1"));
      ANTHESIS_RETURN_IF_ERROR(CheckRotation(ToEigen(*b), "'" + path.string() + "': R2"));
      rect.r1 = *a;
      rect.r2 = *b;
      rect.p1 = *c;
      rect.p2 = *d;
      const cv::FileNode q = in.Find({"Q"});
      if (!q.empty()) {
        auto qm = in.Mat(q, "Q", 4, 4);
        if (!qm.ok()) return qm.error();
        rect.q = *qm;
      }
      file.rectification = rect;
    }
  }
  if (file.layout.empty()) {
    return ParseError(path, "holds no camera: expected camera_matrix + distortion_coefficients, M1 D1 M2 D2, or R T");
  }
  const cv::FileNode rms = in.Find({"avg_reprojection_error", "avg_reprojection_err", "rms"});
  if (!rms.empty() && (rms.isReal() || rms.isInt())) file.rms_px = static_cast<double>(rms);
  return file;
}

// ---------------------------------------------------------------------------------------
// ROS camera_info YAML (yaml-cpp).

Expected<std::vector<double>> RosMatrix(const YAML::Node& root, const fs::path& path, const char* key, int rows, int cols) {
  const YAML::Node node = root[key];
  if (!node) return ParseError(path, std::string("missing ") + key);
  if (!node.IsMap() || !node["data"] || !node["data"].IsSequence()) {
    return ParseError(path, std::string(key) + " must be a map with rows, cols and a data list");
  }
  std::vector<double> data;
  try {
    const int r = node["rows"] ? node["rows"].as<int>() : rows;
    const int c = node["cols"] ? node["cols"].as<int>() : cols;
    for (const YAML::Node& v : node["data"]) data.push_back(v.as<double>());
    if (static_cast<int>(data.size()) != r * c) {
      return ParseError(path, std::string(key) + " says " + std::to_string(r) + "x" + std::to_string(c) + " but holds " +
                                  std::to_string(data.size()) + " values");
    }
    if (rows > 0 && (r != rows || c != cols)) {
      return ParseError(path, std::string(key) + " is " + std::to_string(r) + "x" + std::to_string(c) + ", expected " +
                                  std::to_string(rows) + "x" + std::to_string(cols));
    }
  } catch (const YAML::Exception& e) {
    return ParseError(path, std::string(key) + " has a non-numeric entry: " + e.msg);
  }
  if (!AllFinite(data)) return ParseError(path, std::string(key) + " has a NaN or infinite entry");
  return data;
}

Expected<CalibrationFile> ReadRos(const YAML::Node& root, const fs::path& path) {
  CalibrationFile file;
  file.format = CalibrationFileFormat::kRos;
  file.layout = "ros camera_info";
  int width = 0;
  int height = 0;
  try {
    if (!root["image_width"] || !root["image_height"]) return ParseError(path, "missing image_width or image_height");
    width = root["image_width"].as<int>();
    height = root["image_height"].as<int>();
    if (root["camera_name"]) file.camera_name = root["camera_name"].as<std::string>();
  } catch (const YAML::Exception& e) {
    return ParseError(path, "image size or camera_name is malformed: " + e.msg);
  }
  auto k = RosMatrix(root, path, "camera_matrix", 3, 3);
  if (!k.ok()) return k.error();
  if (!root["distortion_model"]) return ParseError(path, "missing distortion_model");
  std::string model;
  try {
    model = root["distortion_model"].as<std::string>();
  } catch (const YAML::Exception& e) {
    return ParseError(path, "distortion_model is malformed: " + e.msg);
  }
  auto d = RosMatrix(root, path, "distortion_coefficients", -1, -1);
  if (!d.ok()) return d.error();
  std::optional<LensModel> lens;
  std::vector<double> coefficients = *d;
  if (model == "plumb_bob") {
    if (coefficients.size() != 5 && coefficients.size() != 4) {
      return ParseError(path, "plumb_bob needs 5 distortion coefficients, got " + std::to_string(coefficients.size()));
    }
    lens = LensModel::kPinhole5;
  } else if (model == "rational_polynomial") {
    if (coefficients.size() != 8) {
      return ParseError(path, "rational_polynomial needs 8 distortion coefficients, got " + std::to_string(coefficients.size()));
    }
    lens = LensModel::kPinhole8;
  } else if (model == "equidistant" || model == "fisheye") {
    lens = LensModel::kFisheye;
  } else {
    return MakeError(ErrorCode::kUnsupported,
                     "'" + path.string() + "': distortion_model '" + model + "' is not supported (plumb_bob, rational_polynomial, equidistant)");
  }
  cv::Matx33d km;
  for (int i = 0; i < 9; ++i) km.val[i] = (*k)[static_cast<size_t>(i)];
  auto camera = CameraFromMatrices(km, coefficients, lens, width, height, "the");
  if (!camera.ok()) return ParseError(path, camera.error().message);
  file.camera = *camera;
  if (root["rectification_matrix"]) {
    auto r = RosMatrix(root, path, "rectification_matrix", 3, 3);
    if (!r.ok()) return r.error();
    cv::Matx33d rm;
    for (int i = 0; i < 9; ++i) rm.val[i] = (*r)[static_cast<size_t>(i)];
    Eigen::Matrix3d re;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) re(i, j) = rm(i, j);
    }
    ANTHESIS_RETURN_IF_ERROR(CheckRotation(re, "'" + path.string() + "': rectification_matrix"));
    file.ros_rectification = rm;
  }
  if (root["projection_matrix"]) {
    auto p = RosMatrix(root, path, "projection_matrix", 3, 4);
    if (!p.ok()) return p.error();
    cv::Matx34d pm;
    for (int i = 0; i < 12; ++i) pm.val[i] = (*p)[static_cast<size_t>(i)];
    if (!(pm(0, 0) > 0) || !(pm(1, 1) > 0)) return ParseError(path, "projection_matrix focal lengths must be positive");
    file.ros_projection = pm;
  }
  return file;
}

enum class Sniffed { kOpenCvStorage, kYaml, kEmpty };

Expected<Sniffed> Sniff(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return MakeError(ErrorCode::kNotFound, "calibration file '" + path.string() + "' does not exist");
  if (fs::is_directory(path, ec)) return MakeError(ErrorCode::kInvalidArgument, "'" + path.string() + "' is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kIoError, "cannot read '" + path.string() + "'");
  std::string head(256, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  const size_t start = head.find_first_not_of(" \t\r\n");
  if (start == std::string::npos) return Sniffed::kEmpty;
  const std::string text = head.substr(start);
  if (text.rfind("%YAML:", 0) == 0 || text.rfind("<?xml", 0) == 0 || text.rfind("<opencv_storage", 0) == 0 ||
      text[0] == '{') {
    return Sniffed::kOpenCvStorage;
  }
  if (head.find('\0') != std::string::npos) {
    return ParseError(path, "is a binary file, not a calibration file");
  }
  return Sniffed::kYaml;
}

}  // namespace

Status CalibrationFile::Validate() const {
  if (!camera && !right_from_left) return MakeError(ErrorCode::kInvalidArgument, "the calibration file holds no camera");
  if (camera) ANTHESIS_RETURN_IF_ERROR(CheckCamera(*camera, image_size_known, "the camera's"));
  if (right) {
    ANTHESIS_RETURN_IF_ERROR(CheckCamera(*right, image_size_known, "the right camera's"));
    if (camera && camera->lens != right->lens) {
      return MakeError(ErrorCode::kInvalidArgument, "the two cameras of a stereo pair must share a lens model");
    }
    if (camera && (camera->width != right->width || camera->height != right->height)) {
      return MakeError(ErrorCode::kInvalidArgument, "the two cameras of a stereo pair must share an image size");
    }
  }
  if (right_from_left) {
    ANTHESIS_RETURN_IF_ERROR(CheckRotation(right_from_left->RotationMatrix(), "R"));
    if (!right_from_left->translation.allFinite() || right_from_left->translation.norm() <= 0) {
      return MakeError(ErrorCode::kInvalidArgument, "T must be finite and non-zero");
    }
  }
  return Status::Ok();
}

Expected<CalibrationFile> LoadCalibrationFile(const fs::path& path) {
  auto sniffed = Sniff(path);
  if (!sniffed.ok()) return sniffed.error();
  if (*sniffed == Sniffed::kEmpty) return ParseError(path, "is empty");
  Expected<CalibrationFile> file = MakeError(ErrorCode::kInternal, "unread");
  if (*sniffed == Sniffed::kOpenCvStorage) {
    file = ReadOpenCv(path);
  } else {
    YAML::Node root;
    try {
      root = YAML::LoadFile(path.string());
    } catch (const YAML::Exception& e) {
      return ParseError(path, "is not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " + e.msg + ")");
    }
    if (!root.IsMap()) return ParseError(path, "is not a YAML map of calibration keys");
    const YAML::Node k = root["camera_matrix"];
    if (k && k.IsMap() && !k["dt"]) {
      file = ReadRos(root, path);
    } else {
      // OpenCV layout without the %YAML:1.0 header.
      std::ifstream in(path);
      std::stringstream text;
      text << "%YAML:1.0\n---\n" << in.rdbuf();
      const std::string content = text.str();
      file = ReadOpenCv(path, &content);
    }
  }
  if (!file.ok()) return file;
  const Status valid = file->Validate();
  if (!valid.ok()) return ParseError(path, valid.error().message);
  return file;
}

Expected<CalibrationFile> LoadCalibrationFiles(const fs::path& first, const fs::path& second) {
  auto a = LoadCalibrationFile(first);
  if (!a.ok()) return a.error();
  auto b = LoadCalibrationFile(second);
  if (!b.ok()) return b.error();
  if (a->format != b->format) {
    return MakeError(ErrorCode::kInvalidArgument, "'" + first.string() + "' and '" + second.string() + "' are of different formats");
  }
  CalibrationFile out = *a;
  if (a->format == CalibrationFileFormat::kOpenCv) {
    // intrinsics.yml (M1 D1 M2 D2) + extrinsics.yml (R T R1 R2 P1 P2 Q), in either order.
    CalibrationFile intrinsics = a->camera ? *a : *b;
    const CalibrationFile& extrinsics = a->camera ? *b : *a;
    if (!intrinsics.camera || !intrinsics.right || extrinsics.camera || !extrinsics.right_from_left) {
      return MakeError(ErrorCode::kInvalidArgument, "two OpenCV files must be a stereo intrinsics file (M1 D1 M2 D2) and an "
                                                    "extrinsics file (R T)");
    }
    out = intrinsics;
    out.right_from_left = extrinsics.right_from_left;
    out.rectification = extrinsics.rectification;
    out.layout = intrinsics.layout + " + " + extrinsics.layout;
  } else {
    // Left and right camera_info: R1, R2 and P2's baseline give the relative pose.
    if (!a->ros_rectification || !b->ros_rectification || !a->ros_projection || !b->ros_projection) {
      return MakeError(ErrorCode::kInvalidArgument, "a ROS stereo pair needs rectification_matrix and projection_matrix in both files");
    }
    const cv::Matx34d& p1 = *a->ros_projection;
    const cv::Matx34d& p2 = *b->ros_projection;
    const Eigen::Vector3d t_rect(p2(0, 3) / p2(0, 0) - p1(0, 3) / p1(0, 0), p2(1, 3) / p2(1, 1) - p1(1, 3) / p1(1, 1), 0.0);
    if (t_rect.norm() <= 0) {
      return MakeError(ErrorCode::kInvalidArgument, "the right camera_info's projection_matrix has no baseline (P[0,3] = 0)");
    }
    const Eigen::Matrix3d r1 = ToEigen(cv::Mat(*a->ros_rectification));
    const Eigen::Matrix3d r2 = ToEigen(cv::Mat(*b->ros_rectification));
    out.right = b->camera;
    out.right_from_left = Rigid3(r2.transpose() * r1, r2.transpose() * t_rect);
    Rectification rect;
    rect.r1 = cv::Mat(*a->ros_rectification).clone();
    rect.r2 = cv::Mat(*b->ros_rectification).clone();
    rect.p1 = cv::Mat(p1).clone();
    rect.p2 = cv::Mat(p2).clone();
    out.rectification = rect;
    out.ros_rectification.reset();
    out.ros_projection.reset();
    out.layout = "ros camera_info stereo pair";
  }
  const Status valid = out.Validate();
  if (!valid.ok()) return MakeError(ErrorCode::kParseError, valid.error().message);
  return out;
}

namespace {

// Writes through a temporary file and a rename, so a failure never leaves half a file.
Status ReplaceFile(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "'");
  }
  return Status::Ok();
}

cv::Mat Column(const std::vector<double>& values) { return cv::Mat(values, true).reshape(1, static_cast<int>(values.size())); }

std::string Now() {
  const std::time_t t = std::time(nullptr);
  char buffer[64];
  std::strftime(buffer, sizeof buffer, "%a %b %d %H:%M:%S %Y", std::localtime(&t));
  return buffer;
}

const char* RosModelName(LensModel lens) {
  switch (lens) {
    case LensModel::kPinhole5: return "plumb_bob";
    case LensModel::kPinhole8: return "rational_polynomial";
    case LensModel::kFisheye: return "equidistant";
  }
  return "plumb_bob";
}

void EmitRosMatrix(YAML::Emitter& out, const char* key, int rows, int cols, const double* data) {
  out << YAML::Key << key << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rows" << YAML::Value << rows;
  out << YAML::Key << "cols" << YAML::Value << cols;
  out << YAML::Key << "data" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < rows * cols; ++i) out << data[i];
  out << YAML::EndSeq << YAML::EndMap;
}

}  // namespace

Status SaveOpenCvFile(const fs::path& path, const CalibrationFile& file) {
  ANTHESIS_RETURN_IF_ERROR(file.Validate());
  if (!file.camera) return MakeError(ErrorCode::kInvalidArgument, "nothing to write: the file holds no camera");
  std::string ext = Lower(path.extension().string());
  int format = cv::FileStorage::FORMAT_YAML;
  if (ext == ".xml") format = cv::FileStorage::FORMAT_XML;
  if (ext == ".json") format = cv::FileStorage::FORMAT_JSON;
  std::error_code ec;
  if (path.has_parent_path() && !fs::is_directory(path.parent_path(), ec)) {
    return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "': no such directory");
  }
  const fs::path tmp = path.string() + ".tmp";
  try {
    cv::FileStorage out(tmp.string(), cv::FileStorage::WRITE | format);
    if (!out.isOpened()) return MakeError(ErrorCode::kIoError, "cannot open '" + path.string() + "' for writing");
    const CameraModel& c = *file.camera;
    out << "calibration_time" << Now();
    if (file.image_size_known) {
      out << "image_width" << c.width << "image_height" << c.height;
    }
    out << "lens_model" << LensModelName(c.lens);
    out << "fisheye_model" << (c.lens == LensModel::kFisheye ? 1 : 0);
    if (!file.right) {
      out << "camera_matrix" << cv::Mat(c.K());
      out << "distortion_coefficients" << Column(c.distortion);
      if (file.camera_std_dev.size() == 4 + c.distortion.size()) {
        out << "camera_matrix_std_dev" << Column({file.camera_std_dev.begin(), file.camera_std_dev.begin() + 4});
        out << "distortion_coefficients_std_dev" << Column({file.camera_std_dev.begin() + 4, file.camera_std_dev.end()});
      }
    } else {
      out << "M1" << cv::Mat(c.K()) << "D1" << Column(c.distortion);
      out << "M2" << cv::Mat(file.right->K()) << "D2" << Column(file.right->distortion);
    }
    if (file.right_from_left) {
      out << "R" << ToMat(file.right_from_left->RotationMatrix());
      const Eigen::Vector3d& t = file.right_from_left->translation;
      out << "T" << Column({t.x(), t.y(), t.z()});
      if (file.rectification) {
        out << "R1" << file.rectification->r1 << "R2" << file.rectification->r2;
        out << "P1" << file.rectification->p1 << "P2" << file.rectification->p2;
        if (!file.rectification->q.empty()) out << "Q" << file.rectification->q;
      }
    }
    if (std::isfinite(file.rms_px)) out << "avg_reprojection_error" << file.rms_px;
    out.release();
  } catch (const cv::Exception& e) {
    fs::remove(tmp, ec);
    return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "': " + FirstLine(e.what()));
  }
  return ReplaceFile(tmp, path);
}

Status SaveRosFile(const fs::path& path, const CalibrationFile& file, bool right) {
  ANTHESIS_RETURN_IF_ERROR(file.Validate());
  const std::optional<CameraModel>& chosen = right ? file.right : file.camera;
  if (!chosen) return MakeError(ErrorCode::kInvalidArgument, right ? "the file holds no right camera" : "the file holds no camera");
  if (!file.image_size_known) {
    return MakeError(ErrorCode::kInvalidArgument, "the file does not record the image size, which ROS camera_info needs");
  }
  const CameraModel& c = *chosen;
  cv::Matx33d r = cv::Matx33d::eye();
  cv::Matx34d p = cv::Matx34d::zeros();
  if (file.right_from_left && file.right) {
    Rectification rect;
    if (file.rectification) {
      rect = *file.rectification;
    } else {
      auto computed = ComputeRectification(*file.camera, *file.right, *file.right_from_left);
      if (!computed.ok()) return computed.error();
      rect = *computed;
    }
    r = cv::Matx33d(right ? rect.r2 : rect.r1);
    p = cv::Matx34d(right ? rect.p2 : rect.p1);
  } else if (file.ros_rectification && file.ros_projection) {
    r = *file.ros_rectification;
    p = *file.ros_projection;
  } else {
    // As ROS camera_calibration does for a single camera: the undistorted camera matrix that
    // keeps only valid pixels (alpha 0).
    cv::Mat k;
    try {
      if (c.lens == LensModel::kFisheye) {
        cv::fisheye::estimateNewCameraMatrixForUndistortRectify(cv::Mat(c.K()), c.DistortionMat(), cv::Size(c.width, c.height),
                                                                cv::Matx33d::eye(), k, 0.0);
      } else {
        k = cv::getOptimalNewCameraMatrix(cv::Mat(c.K()), c.DistortionMat(), cv::Size(c.width, c.height), 0.0);
      }
    } catch (const cv::Exception& e) {
      return MakeError(ErrorCode::kFailedPrecondition, "cannot compute the ROS projection matrix: " + FirstLine(e.what()));
    }
    k.convertTo(k, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) p(i, j) = k.at<double>(i, j);
    }
  }
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "image_width" << YAML::Value << c.width;
  out << YAML::Key << "image_height" << YAML::Value << c.height;
  std::string name = file.camera_name;
  if (name.empty()) name = file.right ? (right ? "right" : "left") : "camera";
  out << YAML::Key << "camera_name" << YAML::Value << name;
  const cv::Matx33d k = c.K();
  EmitRosMatrix(out, "camera_matrix", 3, 3, k.val);
  out << YAML::Key << "distortion_model" << YAML::Value << RosModelName(c.lens);
  EmitRosMatrix(out, "distortion_coefficients", 1, static_cast<int>(c.distortion.size()), c.distortion.data());
  EmitRosMatrix(out, "rectification_matrix", 3, 3, r.val);
  EmitRosMatrix(out, "projection_matrix", 3, 4, p.val);
  out << YAML::EndMap;
  if (!out.good()) return MakeError(ErrorCode::kInternal, "YAML emitter failed: " + out.GetLastError());
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream stream(tmp);
    if (!stream) return MakeError(ErrorCode::kIoError, "cannot open '" + path.string() + "' for writing");
    stream << out.c_str() << '\n';
    if (!stream) return MakeError(ErrorCode::kIoError, "cannot write '" + path.string() + "'");
  }
  return ReplaceFile(tmp, path);
}

Expected<std::vector<fs::path>> SaveRosFiles(const fs::path& path, const CalibrationFile& file) {
  if (!file.right) {
    ANTHESIS_RETURN_IF_ERROR(SaveRosFile(path, file, false));
    return std::vector<fs::path>{path};
  }
  const fs::path left_path = path.parent_path() / (path.stem().string() + "_left" + path.extension().string());
  const fs::path right_path = path.parent_path() / (path.stem().string() + "_right" + path.extension().string());
  ANTHESIS_RETURN_IF_ERROR(SaveRosFile(left_path, file, false));
  ANTHESIS_RETURN_IF_ERROR(SaveRosFile(right_path, file, true));
  return std::vector<fs::path>{left_path, right_path};
}

}  // namespace anthesis::calibration
