# The layers hold (cmake/WamLayers.cmake): each probe is a one-line source, compiled with exactly
# what a source file of its layer sees (<target>_sources), that includes one header the layer must
# not reach. Its test builds the probe and passes only when the compiler does not find that header.
# The controls include what the layer may use and must build.
function(wam_layering_probe name sources_target header expect)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/${name}.cpp)
  file(CONFIGURE OUTPUT ${source} CONTENT "#include ${header}\nint wam_layering_probe_${name};\n")
  add_library(probe_${name} OBJECT EXCLUDE_FROM_ALL ${source})
  target_link_libraries(probe_${name} PRIVATE ${sources_target})
  add_test(NAME layering.${name} COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target probe_${name})
  # Builds run one at a time in the build tree, apart from the other tests.
  set_tests_properties(layering.${name} PROPERTIES RUN_SERIAL TRUE)
  if(expect STREQUAL "fails")
    string(REGEX REPLACE "^[<\"](.*)[>\"]$" "\\1" bare ${header})
    string(REGEX REPLACE "([.+])" "\\\\\\1" pattern ${bare})
    set_tests_properties(layering.${name} PROPERTIES PASS_REGULAR_EXPRESSION "${pattern}: No such file or directory")
  endif()
endfunction()

wam_layering_probe(pca_cannot_include_io wam_pca_sources "\"io/result_table.hpp\"" fails)
wam_layering_probe(svm_cannot_include_pca wam_svm_sources "\"pca/projection.hpp\"" fails)
wam_layering_probe(io_cannot_include_analysis wam_io_sources "\"analysis/sweep_table.hpp\"" fails)
wam_layering_probe(analysis_cannot_include_hdf5 wam_analysis_sources "<hdf5.h>" fails)
wam_layering_probe(analysis_cannot_include_io_internals wam_analysis_sources "\"io/hdf5_handle.hpp\"" fails)
wam_layering_probe(analysis_cannot_include_cli wam_analysis_sources "\"cli/command.hpp\"" fails)
wam_layering_probe(analysis_cannot_include_mpi wam_analysis_sources "<mpi.h>" fails)
wam_layering_probe(analysis_sees_io_exports wam_analysis_sources "\"io/result_table.hpp\"" builds)
wam_layering_probe(analysis_sees_public_api wam_analysis_sources "\"wamsep/wamsep.hpp\"" builds)
wam_layering_probe(io_sees_hdf5 wam_io_sources "\"io/hdf5_handle.hpp\"" builds)

# What include paths cannot stop: a relative include out of a layer's folder, and HDF5 headers
# named anywhere but io/.
add_test(NAME layering.include_lines
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_include_lines.cmake)

# The plain CLI has no MPI in it (README "MPI"): no MPI symbol, no MPI library.
add_test(NAME layering.plain_cli_has_no_mpi
         COMMAND ${CMAKE_COMMAND} -DBINARY=$<TARGET_FILE:wam-separability> -DWAM_MPI=${WAM_MPI}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_mpi.cmake)
