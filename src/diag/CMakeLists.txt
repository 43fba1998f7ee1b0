# ground::diag: the diagnostics of every part (ground/diag.hpp), spdlog behind it.
ground_library(ground_diag ALIAS ground::diag SOURCES diag.cpp DEPS fmt::fmt)
target_link_libraries(ground_diag PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json)
