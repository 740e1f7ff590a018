# pivot_library(): one way to declare a pivot library.
#
#   pivot_library(<name> [INTERFACE] [SOURCES src...]
#                 [PUBLIC deps...] [PRIVATE deps...])
#
# creates the target pivot_<name> (STATIC, or INTERFACE for header-only) and
#   - its alias pivot::<name> (what other targets and consumers link),
#   - the public include directory <dir>/include (build tree) / include (install),
#   - the project's warnings (pivot_target_warnings; -Werror with PIVOT_WERROR),
#   - install rules for the library and its headers, in the export set
#     pivotTargets (EXPORT_NAME <name>, so an installed consumer links pivot::<name>).
#
# pivot_target_warnings(<target>) adds the warnings to any other target
# (executables, tests); pivot_directory_warnings(<dir>) to every target a
# directory defines that does not use pivot_library yet.

include_guard(GLOBAL)
include(GNUInstallDirs)

# The warning set, applied as PRIVATE compile options (not a linked interface
# target: a static library's private link items are part of its export).
set(PIVOT_WARNING_FLAGS -Wall -Wextra -Wpedantic $<$<BOOL:${PIVOT_WERROR}>:-Werror>)
# GCC 12 at -O2 reports -Wrestrict inside libstdc++'s basic_string::_M_replace
# for `"literal" + std::string` and similar (GCC bug 105329, a false
# positive fixed in GCC 13); it names no line of ours, so it is off for GCC 12.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND PIVOT_WARNING_FLAGS -Wno-restrict)
endif()

function(pivot_target_warnings target)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    return()
  endif()
  target_compile_options(${target} PRIVATE ${PIVOT_WARNING_FLAGS})
endfunction()

function(pivot_directory_warnings dir)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(done ${t} PIVOT_LIBRARY)
    get_target_property(type ${t} TYPE)
    if(NOT done AND NOT type STREQUAL "INTERFACE_LIBRARY" AND NOT type STREQUAL "UTILITY")
      pivot_target_warnings(${t})
    endif()
  endforeach()
endfunction()

function(pivot_library name)
  cmake_parse_arguments(L "INTERFACE" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  set(target pivot_${name})
  if(L_INTERFACE)
    add_library(${target} INTERFACE)
    set(scope INTERFACE)
  else()
    add_library(${target} STATIC ${L_SOURCES})
    set(scope PUBLIC)
    pivot_target_warnings(${target})
  endif()
  add_library(pivot::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name} PIVOT_LIBRARY TRUE)
  target_compile_features(${target} ${scope} cxx_std_20)
  target_include_directories(${target} ${scope}
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(L_PUBLIC)
    target_link_libraries(${target} ${scope} ${L_PUBLIC})
  endif()
  if(L_PRIVATE)
    if(L_INTERFACE)
      message(FATAL_ERROR "pivot_library(${name} INTERFACE): a header-only library has no PRIVATE dependencies")
    endif()
    target_link_libraries(${target} PRIVATE ${L_PRIVATE})
  endif()
  install(TARGETS ${target} EXPORT pivotTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/include)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()
