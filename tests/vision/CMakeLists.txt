# Vision tests: tests/vision/<file>_test.cc mirrors vision/<file>.h.

# 2D vision (issue 2): executable vision_2d_tests.

# Depth and 3D localisation (issue 3): executable vision_stereo_tests.
