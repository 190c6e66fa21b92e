# ctest's Install.ConsumerProjectUsesTheInstalledPackage: installs the build tree into a fresh
# prefix, configures and builds tests/install/consumer against it with find_package(Glove) and
# nothing from the source or build tree, and runs the program.
# -D BUILD_DIR (Glove's build tree), SOURCE_DIR (tests/install/consumer), GLOVE_SOURCE_ROOT,
# WORK_DIR, GENERATOR.
foreach(v BUILD_DIR SOURCE_DIR GLOVE_SOURCE_ROOT WORK_DIR GENERATOR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "check_install.cmake: -D${v}=... is required")
  endif()
endforeach()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ok")
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f include/glove/calibrate/calibrator.h include/glove/common/error.h
          lib/cmake/Glove/GloveConfig.cmake lib/cmake/Glove/GloveConfigVersion.cmake bin/glove
          share/doc/glove/LICENSE-webxr-generic-hand.md)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "the installed package has no ${f}")
  endif()
endforeach()
# The exported targets name no path of the trees they were built in.
file(GLOB exports ${prefix}/lib/cmake/Glove/*.cmake)
foreach(f ${exports})
  file(READ ${f} text)
  foreach(tree ${GLOVE_SOURCE_ROOT} ${BUILD_DIR})
    string(FIND "${text}" "${tree}/" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "${f} names ${tree}, which a user of the package does not have")
    endif()
  endforeach()
endforeach()
file(GLOB_RECURSE sources ${prefix}/include/*.cpp)
if(sources)
  message(FATAL_ERROR "sources installed as headers: ${sources}")
endif()

# The consumer sees only the prefix: a copy of its sources outside both trees.
file(COPY ${SOURCE_DIR}/ DESTINATION ${WORK_DIR}/src)
run("configure the consumer" ${CMAKE_COMMAND} -S ${WORK_DIR}/src -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix})
run("build the consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
file(MAKE_DIRECTORY ${WORK_DIR}/out)
run("run the consumer" ${WORK_DIR}/build/glove_consumer ${WORK_DIR}/out)
message(STATUS "${last_output}")
foreach(f observed_0.png convergence.png)
  if(NOT EXISTS ${WORK_DIR}/out/${f})
    message(FATAL_ERROR "the consumer wrote no ${f}")
  endif()
endforeach()
run("the installed glove" ${prefix}/bin/glove --version)
