solar_add_gtest(NAME test_channels
  SOURCES channels/test_encode.cpp channels/test_decode.cpp channels/test_joint.cpp
          channels/test_bias.cpp channels/test_bad_input.cpp channels/test_fixed_channels.cpp
  LIBS solar::channels
  LABELS unit)

# Separate binary: it replaces the global allocation functions to count calls.
solar_add_gtest(NAME test_channels_alloc
  SOURCES channels/test_no_alloc.cpp
  LIBS solar::channels solar_test_support
  LABELS unit)
target_compile_definitions(test_channels_alloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)

solar_add_gtest(NAME test_learn
  SOURCES learn/test_qhebb.cpp learn/test_model_io.cpp learn/test_regression.cpp
    learn/test_familiarity.cpp learn/test_qhebb_fixed.cpp
  LIBS solar::learn
  LABELS unit)

solar_add_gtest(NAME test_learn_alloc
  SOURCES learn/test_learn_no_alloc.cpp
  LIBS solar::learn solar_test_support
  LABELS unit)
target_compile_definitions(test_learn_alloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)

solar_add_gtest(NAME test_features
  SOURCES features/test_road_features.cpp features/test_road_features_fixed.cpp
  LIBS solar::features
  LABELS unit)
if(SOLAR_BUILD_TOOLS)
  target_link_libraries(test_features PRIVATE opencv_imgproc)
  target_compile_definitions(test_features PRIVATE SOLAR_TEST_OPENCV)
endif()

solar_add_gtest(NAME test_numeric
  SOURCES numeric/test_fixed.cpp numeric/test_math.cpp
  LIBS solar::numeric
  LABELS unit)

solar_add_gtest(NAME test_track
  SOURCES track/test_df_tracker.cpp
  LIBS solar::track
  LABELS unit)

# Separate binary: it replaces the global allocation functions to count calls.
solar_add_gtest(NAME test_track_alloc
  SOURCES track/test_track_no_alloc.cpp
  LIBS solar::track solar_test_support
  LABELS unit)
target_compile_definitions(test_track_alloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)
