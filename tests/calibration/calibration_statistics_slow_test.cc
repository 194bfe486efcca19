// Reported standard deviations against the observed spread over 100 noisy trials per lens
// model (label slow).
#include "tests/calibration/statistics_support.h"

namespace anthesis::calibration::testing {
namespace {

class CalibrationStatisticsSlow : public ::testing::TestWithParam<LensModel> {};

TEST_P(CalibrationStatisticsSlow, ReportedStdDevsMatchTheSpread) { ExpectWithinFactor(Trials(GetParam(), 100), 1.5); }

INSTANTIATE_TEST_SUITE_P(AllLenses, CalibrationStatisticsSlow,
                         ::testing::Values(LensModel::kPinhole5, LensModel::kPinhole8, LensModel::kFisheye),
                         [](const auto& info) { return std::string(LensModelName(info.param)); });

}  // namespace
}  // namespace anthesis::calibration::testing
