# Protocol tests: the C99 vector test (plain CTest) and the GoogleTest suite.
file(GLOB PROTOCOL_VECTORS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/protocol/vectors/*.txt)

add_executable(test_protocol_c test_vectors_c.c)
target_link_libraries(test_protocol_c PRIVATE robotlink)
find_library(PROTOCOL_TEST_LIBM m)
if(PROTOCOL_TEST_LIBM)
  target_link_libraries(test_protocol_c PRIVATE ${PROTOCOL_TEST_LIBM})
endif()
ground_c_target(test_protocol_c)
add_test(NAME protocol.vectors_c COMMAND test_protocol_c ${PROTOCOL_VECTORS})
set_tests_properties(protocol.vectors_c PROPERTIES TIMEOUT 60 LABELS protocol)

ground_add_test(NAME test_protocol
  SOURCES test_codec.cpp test_vectors.cpp test_bad_input.cpp test_wire.cpp
  LIBS ground_core robotlink
  LABELS protocol)
target_compile_definitions(test_protocol PRIVATE
  GROUND_VECTORS_DIR="${PROJECT_SOURCE_DIR}/protocol/vectors")
ground_cxx_target(test_protocol)
