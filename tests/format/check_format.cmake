# The C++ sources follow .clang-format: clang-format --dry-run --Werror on every .cpp/.hpp of
# the project (run by ctest as format_check; `clang-format -i FILE` fixes a file).
file(GLOB_RECURSE sources LIST_DIRECTORIES false
     ${SOURCE_DIR}/include/*.hpp ${SOURCE_DIR}/src/*.cpp ${SOURCE_DIR}/src/*.hpp
     ${SOURCE_DIR}/apps/*.cpp ${SOURCE_DIR}/apps/*.hpp ${SOURCE_DIR}/tests/*.cpp ${SOURCE_DIR}/tests/*.hpp
     ${SOURCE_DIR}/bench/*.cpp ${SOURCE_DIR}/bench/*.hpp ${SOURCE_DIR}/examples/*.cpp
     ${SOURCE_DIR}/python/*.cpp)
list(LENGTH sources count)
execute_process(COMMAND ${CLANG_FORMAT} --style=file --dry-run --Werror ${sources}
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "clang-format: files differ from .clang-format:\n${err}")
endif()
message(STATUS "${count} files follow .clang-format")
