# OMPL without its exported OMPL_LIBRARIES: on Debian that list names boost .so files that only
# the boost -dev packages provide. libompl itself links its runtime dependencies, so an imported
# target with the header directory and the library is all we need.
find_path(OMPL_LIB_INCLUDE_DIR ompl/base/spaces/DubinsStateSpace.h PATH_SUFFIXES ompl-1.5 ompl)
find_library(OMPL_LIB_LIBRARY NAMES ompl)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OmplLib DEFAULT_MSG OMPL_LIB_INCLUDE_DIR OMPL_LIB_LIBRARY)
if(OmplLib_FOUND AND NOT TARGET ompl::ompl)
  add_library(ompl::ompl UNKNOWN IMPORTED)
  set_target_properties(ompl::ompl PROPERTIES IMPORTED_LOCATION "${OMPL_LIB_LIBRARY}"
                        INTERFACE_INCLUDE_DIRECTORIES "${OMPL_LIB_INCLUDE_DIR}")
endif()
