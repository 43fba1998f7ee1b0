# Protocol tests: the C99 vector test (plain CTest) and the GoogleTest suite. The vector files
# are listed in protocol/CMakeLists.txt (GROUND_PROTOCOL_VECTORS).

add_executable(test_protocol_c test_vectors_c.c)
target_link_libraries(test_protocol_c PRIVATE ground::robotlink ground::libm)
ground_c_target(test_protocol_c)
ground_add_test(NAME protocol.vectors_c COMMAND test_protocol_c ${GROUND_PROTOCOL_VECTORS}
  LABELS protocol TIMEOUT 60)

ground_add_test(NAME test_protocol
  SOURCES test_codec.cpp test_vectors.cpp test_bad_input.cpp test_wire.cpp
  LIBS ground::core ground::robotlink
  LABELS protocol)
target_compile_definitions(test_protocol PRIVATE
  GROUND_VECTORS_DIR="${PROJECT_SOURCE_DIR}/protocol/vectors")
ground_cxx_target(test_protocol)
