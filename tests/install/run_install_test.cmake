# Installs the already-built library into a fresh prefix, then configures, builds and runs two
# downstream projects against it: core_consumer (find_package(uavkf COMPONENTS core),
# uavkf::core, <uavkf/core.hpp>: must neither find nor link HDF5) and full_consumer
# (find_package(uavkf), uavkf::uavkf, <uavkf/uavkf.hpp>), with the compiler and the sanitizer
# flags the library was built with (unoptimised: they are compiled to be linked and run once,
# and at -O3 the two took 20 s to compile under the sanitizer flags against 14 s at -O0).
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(h uavkf/core.hpp uavkf/uavkf.hpp)
  if(NOT EXISTS ${prefix}/include/${h})
    message(FATAL_ERROR "${h} was not installed under ${prefix}/include")
  endif()
endforeach()
foreach(consumer core_consumer full_consumer)
  set(build ${WORK_DIR}/${consumer}-build)
  run(${CMAKE_COMMAND} -S ${CONSUMER_DIR}/${consumer} -B ${build} -G Ninja
      -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=
      -DCMAKE_CXX_COMPILER=${CONSUMER_CXX} "-DCMAKE_CXX_FLAGS=${CONSUMER_FLAGS}")
  run(${CMAKE_COMMAND} --build ${build} -v)
  run(${build}/consumer ${build}/log)
endforeach()
# The core consumer's link line and binary: no HDF5.
file(READ ${WORK_DIR}/core_consumer-build/build.ninja core_ninja)
string(FIND "${core_ninja}" "hdf5" at)
if(NOT at EQUAL -1)
  message(FATAL_ERROR "the uavkf::core consumer links HDF5:\n${core_ninja}")
endif()
execute_process(COMMAND ldd ${WORK_DIR}/core_consumer-build/consumer OUTPUT_VARIABLE libs)
if(libs MATCHES "hdf5")
  message(FATAL_ERROR "the uavkf::core consumer loads HDF5:\n${libs}")
endif()
message(STATUS "core and full consumers built against ${prefix} and ran; the core one without HDF5")
