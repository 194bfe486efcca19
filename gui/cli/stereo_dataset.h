// Folders of rectified stereo pairs with ground-truth disparity, in Middlebury's layouts, for
// `anthesis bench stereo`. A data folder is one scene folder or a folder of scene folders; in
// each scene folder:
//   - pair.json (optional) names the files: {"left": "a.png", "right": "b.png",
//     "ground_truth": "gt.pgm", "gt_scale": 16, "max_disparity": 15} (paths relative to the
//     folder; gt_scale and max_disparity optional);
//   - otherwise left/right are the lowest and highest numbered im<N>/view<N> images (or
//     left.* / right.*), the ground truth disp<N>[GT].{pfm,pgm,png} of the left number (or
//     disp0GT.pfm, gt.*, disp.*).
// Ground-truth scale (disparity = stored value / scale): the manifest's, 1 for PFM, else
// estimated as the power of two that best maps the stored values onto a census disparity of
// the pair (Middlebury's 8-bit maps use 4, 8 or 16). Maximum disparity: the manifest's,
// calib.txt's ndisp - 1 (Middlebury 2014), else the ground truth's largest value + 1.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/base/expected.h"

namespace anthesis::cli {

struct StereoScene {
  std::string name;  // the folder's name
  std::filesystem::path left;
  std::filesystem::path right;
  std::filesystem::path ground_truth;
  double gt_scale = 0.0;      // stored value / scale = disparity in px; 0 = not known yet
  std::string gt_scale_source;  // "manifest", "pfm", "estimated"
  int max_disparity = -1;       // -1 = not known yet
  std::string max_disparity_source;  // "manifest", "calib.txt", "ground truth"
};

// The scenes under `dir`, sorted by name. Errors: no such folder, no scene found (the message
// says what was looked for), a malformed pair.json.
Expected<std::vector<StereoScene>> DiscoverStereoScenes(const std::filesystem::path& dir);

struct LoadedStereoScene {
  StereoScene scene;  // with gt_scale and max_disparity filled in
  cv::Mat left;       // CV_8UC3 BGR
  cv::Mat right;      // CV_8UC3 BGR
  cv::Mat ground_truth;  // CV_32FC1 px, <= 0 or +inf where unknown
};

// Reads the images, converts the ground truth to px and fills in the scale and the maximum
// disparity. Errors: unreadable files, sizes that differ, a ground truth with no known pixel.
Expected<LoadedStereoScene> LoadStereoScene(const StereoScene& scene);

}  // namespace anthesis::cli
