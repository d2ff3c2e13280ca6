# io: reads and writes files, nothing else. HDF5 is private to it: linked by the libraries this build
# found, and in the installed package by the consumer's own find_package(HDF5)
# (cmake/wam_separabilityConfig.cmake.in), never by this machine's paths.
set(WAM_IO_HDF5 "$<INSTALL_INTERFACE:HDF5::HDF5>")
foreach(library IN LISTS HDF5_C_LIBRARIES)
  list(APPEND WAM_IO_HDF5 "$<BUILD_INTERFACE:${library}>")
endforeach()
wam_layer_library(wam_io LAYER io
  SOURCES
    atomic_output.cpp csv_reader.cpp dump_image.cpp dump_reader.cpp dump_validation.cpp dump_writer.cpp
    error.cpp file_validator.cpp fnv1a.cpp hdf5_document.cpp hdf5_reader.cpp hdf5_util.cpp hdf5_write.cpp input_file.cpp
    layout_advice.cpp output_set.cpp printable_text.cpp read_trace.cpp result_table.cpp value.cpp value_digest.cpp
    float16_read.cpp half_to_float.cpp  # float16 dumps' values
    hdf5_walk.cpp  # result files read whole in a validating child
  EXPORTED_HEADERS
    atomic_output.hpp csv_reader.hpp dump_writer.hpp fnv1a.hpp hdf5_document.hpp hdf5_reader.hpp input_file.hpp json_writer.hpp
    output_set.hpp printable_text.hpp read_limits.hpp read_trace.hpp result_table.hpp value.hpp value_digest.hpp
    half_to_float.hpp basis_format.hpp dynamics_format.hpp gains_format.hpp reach_format.hpp
    hdf5_walk.hpp
  PRIVATE_LIBRARIES wam_hdf5_headers fmt::fmt
  LINK_ONLY ${WAM_IO_HDF5} fmt::fmt)
