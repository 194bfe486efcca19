// Reported standard deviations against the observed spread, short pinhole5 run (default
// suite); calibration_statistics_slow_test.cc sweeps every lens model with more trials.
#include "tests/calibration/statistics_support.h"

namespace anthesis::calibration::testing {
namespace {

// 20 trials: the sample std dev itself is only known to ~16 %, so the factor 1.5 floor holds
// with room for that.
TEST(CalibrationStatistics, ReportedStdDevsMatchTheSpreadPinhole5) { ExpectWithinFactor(Trials(LensModel::kPinhole5, 20), 1.5); }

}  // namespace
}  // namespace anthesis::calibration::testing
