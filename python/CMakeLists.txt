# The uavkf Python package: the compiled core (_uavkf, pybind11 + numpy) and the pure-Python
# parts (the report), assembled in build/python/uavkf so that `PYTHONPATH=build/python
# python3 -c "import uavkf"` works after a build; `make install` installs the same folder.
set(PYBIND11_FINDPYTHON ON)  # the Python3 found at the top level (Debian's /usr/bin/python3)
find_package(pybind11 2.6 CONFIG REQUIRED)

set(UAVKF_PYTHON_BUILD_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "")
pybind11_add_module(_uavkf MODULE NO_EXTRAS bindings.cpp)  # no LTO: link time on 2 cores
target_link_libraries(_uavkf PRIVATE uavkf::uavkf uavkf_scenario)
set_target_properties(_uavkf PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${UAVKF_PYTHON_BUILD_DIR}/uavkf
  CXX_VISIBILITY_PRESET hidden)

set(UAVKF_PYTHON_SOURCES uavkf/__init__.py uavkf/report.py)
set(copied "")
foreach(f ${UAVKF_PYTHON_SOURCES})
  add_custom_command(OUTPUT ${UAVKF_PYTHON_BUILD_DIR}/${f}
                     COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${UAVKF_PYTHON_BUILD_DIR}/${f}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  list(APPEND copied ${UAVKF_PYTHON_BUILD_DIR}/${f})
endforeach()
add_custom_target(uavkf_python ALL DEPENDS ${copied} _uavkf)

install(TARGETS _uavkf LIBRARY DESTINATION ${UAVKF_PYTHON_INSTALL_DIR}/uavkf)
install(FILES ${UAVKF_PYTHON_SOURCES} DESTINATION ${UAVKF_PYTHON_INSTALL_DIR}/uavkf)
