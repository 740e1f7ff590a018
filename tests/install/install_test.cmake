# cmake -P script behind the ctest `install.find_package_consumer`.
# Inputs: PIVOT_BUILD_DIR, WORK_DIR, CONSUMER_DIR, CXX_COMPILER, BUILD_TYPE, EXTRA_FLAGS.
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

run("install" ${CMAKE_COMMAND} --install "${PIVOT_BUILD_DIR}" --prefix "${prefix}")
foreach(f lib/cmake/pivot/pivotConfig.cmake lib/cmake/pivot/pivotTargets.cmake
          include/pivot/kinematics/kinematics.hpp include/pivot/kinematics/least_squares.hpp
          include/pivot/interp/controller.hpp bin/pivot share/pivot/machines/bc-trunnion.yaml)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "install did not write ${prefix}/${f}")
  endif()
endforeach()
# The install must not point back into the source or build tree.
file(GLOB_RECURSE cmake_files "${prefix}/lib/cmake/pivot/*.cmake")
foreach(f IN LISTS cmake_files)
  file(READ "${f}" text)
  string(FIND "${text}" "${PIVOT_BUILD_DIR}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "${f} names the build tree ${PIVOT_BUILD_DIR}")
  endif()
endforeach()

# The installed binary is relocatable: from a folder of its own it finds a
# shipped machine by name in ../share/pivot/machines.
file(MAKE_DIRECTORY "${WORK_DIR}/elsewhere")
file(WRITE "${WORK_DIR}/elsewhere/p.nc" "G21 G90 G0 X1. Y2.\nM30\n")
execute_process(COMMAND "${prefix}/bin/pivot" run p.nc --machine mill-3axis --no-save
  WORKING_DIRECTORY "${WORK_DIR}/elsewhere" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "installed pivot run by machine name failed (${rc}):\n${out}\n${err}")
endif()

run("consumer configure" ${CMAKE_COMMAND} -S "${CONSUMER_DIR}" -B "${WORK_DIR}/build"
    "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}" "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}"
    "-DCMAKE_CXX_FLAGS=${EXTRA_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${EXTRA_FLAGS}")
run("consumer build" ${CMAKE_COMMAND} --build "${WORK_DIR}/build")
run("consumer run" "${WORK_DIR}/build/pivot_consumer")
message(STATUS "${last_output}")
file(REMOVE_RECURSE "${WORK_DIR}")
