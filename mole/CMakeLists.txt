add_library(molesim_mole
  tip.cpp
  three_mass.cpp
)
target_include_directories(molesim_mole PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(molesim_mole PUBLIC molesim_warnings Eigen3::Eigen Boost::headers)
target_link_libraries(molesim_mole PRIVATE
  SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
