#include "gui/cli/pfm_io.h"

#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "tests/support/test_data.h"

namespace anthesis::cli {
namespace {

namespace fs = std::filesystem;

TEST(Pfm, RoundTripsValuesIncludingInfinity) {
  const fs::path dir = testing::MakeTempDir("pfm");
  cv::Mat image(3, 4, CV_32FC1);
  for (int i = 0; i < 12; ++i) image.at<float>(i / 4, i % 4) = 0.25f * i - 1.0f;
  image.at<float>(1, 2) = std::numeric_limits<float>::infinity();
  ASSERT_TRUE(WritePfm(dir / "a.pfm", image).ok());
  const auto back = ReadPfm(dir / "a.pfm");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->type(), CV_32FC1);
  EXPECT_EQ(cv::countNonZero(*back != image), 0);  // inf == inf
  // Rows are stored bottom first, as OpenCV's reader (an independent one) also expects.
  const cv::Mat opencv = cv::imread((dir / "a.pfm").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(opencv.size(), image.size());
  EXPECT_EQ(opencv.at<float>(0, 1), image.at<float>(0, 1));
  EXPECT_EQ(opencv.at<float>(2, 3), image.at<float>(2, 3));
  fs::remove_all(dir);
}

TEST(Pfm, ReadsBigEndianFilesAndThreeChannels) {
  const fs::path dir = testing::MakeTempDir("pfm-be");
  {
    std::ofstream out(dir / "be.pfm", std::ios::binary);
    out << "Pf\n2 1\n1.0\n";
    const unsigned char values[] = {0x40, 0x20, 0x00, 0x00, 0xC1, 0x00, 0x00, 0x00};  // 2.5, -8
    out.write(reinterpret_cast<const char*>(values), sizeof(values));
  }
  const auto be = ReadPfm(dir / "be.pfm");
  ASSERT_TRUE(be.ok()) << be.error().message;
  EXPECT_FLOAT_EQ(be->at<float>(0, 0), 2.5f);
  EXPECT_FLOAT_EQ(be->at<float>(0, 1), -8.0f);
  cv::Mat colour(2, 2, CV_32FC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(WritePfm(dir / "c.pfm", colour).ok());
  const auto c = ReadPfm(dir / "c.pfm");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->type(), CV_32FC3);
  EXPECT_EQ(c->at<cv::Vec3f>(1, 1), cv::Vec3f(1, 2, 3));
  fs::remove_all(dir);
}

TEST(Pfm, MalformedFilesGiveClearErrors) {
  const fs::path dir = testing::MakeTempDir("pfm-bad");
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return dir / name;
  };
  struct Case {
    fs::path path;
    std::string message;
  };
  const Case cases[] = {
      {dir / "missing.pfm", "does not exist"},
      {write("magic.pfm", "P6\n2 2\n255\n"), "not a PFM"},
      {write("header.pfm", "Pf\n2"), "truncated PFM header"},
      {write("size.pfm", "Pf\n0 2\n-1\n"), "invalid PFM size"},
      {write("text.pfm", "Pf\ntwo 2\n-1\n"), "malformed"},
      {write("short.pfm", std::string("Pf\n2 2\n-1\n") + std::string(7, '\0')), "truncated"},
      {dir, "directory"},
  };
  for (const Case& c : cases) {
    const auto r = ReadPfm(c.path);
    ASSERT_FALSE(r.ok()) << c.path;
    EXPECT_NE(r.error().message.find(c.message), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(WritePfm(dir / "x.pfm", cv::Mat(2, 2, CV_8UC1)).ok());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace anthesis::cli
