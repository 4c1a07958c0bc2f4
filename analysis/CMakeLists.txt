# The analysis of run records, in one place for the app and the diagnosis: the penetration-phase fit,
# the tip ranking (cones by depth or progress, the ogive against them), the summary.json builders.
add_library(molesim_analysis penetration.cpp tip_ranking.cpp summary.cpp)
target_include_directories(molesim_analysis PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_analysis PUBLIC molesim_io nlohmann_json::nlohmann_json PRIVATE molesim_warnings)
