# cmake -DINPUT=file -DOUTPUT=file.cpp -DSYMBOL=name -P embed_text.cmake
# Writes a C++ source defining `std::string_view ground::cli::SYMBOL()` that returns the
# text of INPUT, compiled in (the live view's page: src/cli/view.html). A raw string literal:
# INPUT must not contain its delimiter.
file(READ "${INPUT}" text)
set(delim "ground_text")  # at most 16 characters (C++ [lex.string])
string(FIND "${text}" ")${delim}\"" found)
if(NOT found EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw string delimiter ${delim}")
endif()
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${INPUT} by scripts/cmake/embed_text.cmake: do not edit.\n"
  "#include <string_view>\n\nnamespace ground::cli {\n\n"
  "std::string_view ${SYMBOL}() {\n  static constexpr char text[] = R\"${delim}(${text})${delim}\";\n"
  "  return {text, sizeof text - 1};\n}\n\n}  // namespace ground::cli\n")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different "${OUTPUT}.tmp" "${OUTPUT}")
file(REMOVE "${OUTPUT}.tmp")
