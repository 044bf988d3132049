# C++ and Python bindings generated at build time with Debian's lcm-gen 1.3.1,
# called by full path: the PyPI lcm wheel puts its own lcm-gen first on PATH.
find_program(LCM_GEN lcm-gen PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT LCM_GEN)
  find_program(LCM_GEN lcm-gen REQUIRED)
endif()

file(GLOB CONTACT_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(LCM_CPP_DIR ${CMAKE_BINARY_DIR}/lcm_cpp)
set(LCM_PY_DIR ${CMAKE_BINARY_DIR}/lcm_py)
set(gen_hpp "")
set(gen_py "")
foreach(f ${CONTACT_LCM_FILES})
  get_filename_component(name ${f} NAME_WE)
  list(APPEND gen_hpp ${LCM_CPP_DIR}/contact_estimation/${name}.hpp)
  list(APPEND gen_py ${LCM_PY_DIR}/contact_estimation/${name}.py)
endforeach()

add_custom_command(
  OUTPUT ${gen_hpp} ${gen_py}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${LCM_CPP_DIR} ${LCM_PY_DIR}
  COMMAND ${LCM_GEN} --cpp --cpp-hpath ${LCM_CPP_DIR} ${CONTACT_LCM_FILES}
  COMMAND ${LCM_GEN} --python --ppath ${LCM_PY_DIR} ${CONTACT_LCM_FILES}
  DEPENDS ${CONTACT_LCM_FILES}
  COMMENT "lcm-gen: contact_estimation types"
  VERBATIM)
add_custom_target(lcm_types_gen ALL DEPENDS ${gen_hpp} ${gen_py})

add_library(contact_lcm_types INTERFACE)
add_dependencies(contact_lcm_types lcm_types_gen)
target_include_directories(contact_lcm_types SYSTEM INTERFACE ${LCM_CPP_DIR})
target_link_libraries(contact_lcm_types INTERFACE PkgConfig::LCM)
set(CONTACT_LCM_PY_DIR ${LCM_PY_DIR} CACHE INTERNAL "generated Python LCM types")
