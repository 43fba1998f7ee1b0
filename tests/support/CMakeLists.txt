# test_support: helpers for tests that run the real binary or use real files.
add_library(test_support STATIC support.cpp)
target_include_directories(test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(test_support PUBLIC GTest::gtest)
target_compile_definitions(test_support PRIVATE GROUND_BINARY="$<TARGET_FILE:ground>")
ground_cxx_target(test_support)
ground_glue_target(test_support)
