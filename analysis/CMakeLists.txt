# analysis: composes io, pca and svm into separability, pairwise, grouping, prediction and basis.
wam_layer_library(wam_analysis LAYER analysis
  SOURCES
    axis_selection.cpp basis_file.cpp chance_level.cpp contrast_rows.cpp metric_sweep.cpp pairing.cpp pairwise.cpp pairwise_grouping.cpp point_scaling.cpp
    separability_metric.cpp significance.cpp slab_buffer.cpp slab_pipeline.cpp steerability.cpp subspace_basis.cpp
    sweep_memory.cpp sweep_table.cpp sweep_warnings.cpp synthetic_dump.cpp task_grouping.cpp wa_lqr.cpp wa_lqr_gains.cpp
  EXPORTED_HEADERS
    basis_file.hpp contrast_rows.hpp pairing.hpp random_stream.hpp significance.hpp sweep_table.hpp
    sweep_warnings.hpp synthetic_dump.hpp wa_lqr_gains.hpp
  PUBLIC_LIBRARIES wam_io wam_pca wam_svm
  PRIVATE_LIBRARIES fmt::fmt Threads::Threads Boost::headers
  LINK_ONLY fmt::fmt Threads::Threads)
