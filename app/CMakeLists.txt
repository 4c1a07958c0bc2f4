add_executable(molesim main.cpp)
target_link_libraries(molesim PRIVATE molesim_diagnosis molesim_analysis molesim_runs CLI11::CLI11)
target_compile_definitions(molesim PRIVATE MOLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(molesim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
