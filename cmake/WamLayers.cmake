# The layers (README.md, "Layers") as build targets that see only what they may use.
#
# A source file of layer L compiles against
#   - include/        the public API (target wam_api; installed),
#   - its own folder  through build/layers/<target>/own/L, a link to L/, and
#   - the layers its target links, through their views: build/layers/<target>/exported/L holds one
#                     link per header the layer lists in EXPORTED_HEADERS, and nothing else.
# The project root is on no include path of a layer: "io/hdf5_handle.hpp" (not exported) or
# "analysis/..." from io/, pca/ or svm/ (an upper layer) is not found, and HDF5's headers are a
# private include path of wam_io. tests/layering checks that such includes fail to compile.

# build/layers/<target>/own/<layer> -> the current source folder; returns the include root.
function(wam_own_view target layer out_root)
  set(root ${PROJECT_BINARY_DIR}/layers/${target})
  file(REMOVE_RECURSE ${root})
  file(MAKE_DIRECTORY ${root}/own)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${root}/own/${layer} SYMBOLIC)
  set(${out_root} ${root} PARENT_SCOPE)
endfunction()

# wam_layer_library(<target> LAYER <folder> SOURCES ... [EXPORTED_HEADERS ...]
#                   [PUBLIC_LIBRARIES ...] [PRIVATE_LIBRARIES ...] [LINK_ONLY ...])
# PRIVATE_LIBRARIES: usage requirements of this layer's sources only (headers, definitions);
# LINK_ONLY: what the static archive needs at the final link (libraries, not their headers).
function(wam_layer_library target)
  cmake_parse_arguments(ARG "" "LAYER" "SOURCES;EXPORTED_HEADERS;PUBLIC_LIBRARIES;PRIVATE_LIBRARIES;LINK_ONLY" ${ARGN})
  wam_own_view(${target} ${ARG_LAYER} root)
  file(MAKE_DIRECTORY ${root}/exported/${ARG_LAYER})
  foreach(header IN LISTS ARG_EXPORTED_HEADERS)
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${header})
      message(FATAL_ERROR "${target}: exported header ${ARG_LAYER}/${header} does not exist")
    endif()
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${header} ${root}/exported/${ARG_LAYER}/${header} SYMBOLIC)
  endforeach()

  # What a source file of this layer sees: used by the library and by the layering probes.
  add_library(${target}_sources INTERFACE)
  target_include_directories(${target}_sources INTERFACE ${root}/own)
  target_link_libraries(${target}_sources INTERFACE wam_api ${ARG_PUBLIC_LIBRARIES} ${ARG_PRIVATE_LIBRARIES} wam_warnings)

  add_library(${target} STATIC ${ARG_SOURCES})
  target_link_libraries(${target} PUBLIC wam_api ${ARG_PUBLIC_LIBRARIES} PRIVATE $<BUILD_INTERFACE:${target}_sources>)
  target_include_directories(${target} INTERFACE $<BUILD_INTERFACE:${root}/exported>)
  foreach(library IN LISTS ARG_LINK_ONLY)
    target_link_libraries(${target} INTERFACE $<LINK_ONLY:${library}>)
  endforeach()
endfunction()
