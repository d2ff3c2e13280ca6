# parallel: the MPI job (rank, gather, abort) behind analysis/work_split.hpp. Built only where MPI
# is wanted (-DWAM_MPI=ON, or the MPI test CLI); the analysis layer below it never sees MPI.
wam_layer_library(wam_parallel LAYER parallel
  SOURCES mpi_job.cpp
  EXPORTED_HEADERS mpi_job.hpp
  PUBLIC_LIBRARIES wam_analysis
  PRIVATE_LIBRARIES MPI::MPI_C
  LINK_ONLY MPI::MPI_C)
