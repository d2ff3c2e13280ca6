# analysis: composes io, pca and svm into separability, pairwise, grouping, prediction and basis.
wam_layer_library(wam_analysis LAYER analysis
  SOURCES
    axis_selection.cpp basis_file.cpp chance_level.cpp contrast_rows.cpp distributed_basis.cpp distributed_sweep.cpp dump_dynamics.cpp
    dynamics_file.cpp dynamics_overlap.cpp gains_file.cpp result_file_checks.cpp linear_map_fit.cpp metric_sweep.cpp pairing.cpp pairwise.cpp pairwise_grouping.cpp point_scaling.cpp
    result_bytes.cpp separability_metric.cpp significance.cpp slab_buffer.cpp slab_pipeline.cpp steerability.cpp subspace_basis.cpp sweep_memory.cpp
    subspace_overlap.cpp sweep_table.cpp sweep_warnings.cpp synthetic_dump.cpp task_grouping.cpp wa_lqr.cpp wa_lqr_gains.cpp work_split.cpp
    pairwise_tables.cpp basis_sweep.cpp paired_contrast.cpp contrast_flip_tables.cpp transfer_tables.cpp controller_verdicts.cpp reach_verdicts.cpp threshold_fit.cpp
  EXPORTED_HEADERS
    basis_file.hpp column_table.hpp contrast_rows.hpp distributed_basis.hpp dump_dynamics.hpp dynamics_file.hpp dynamics_overlap.hpp gains_file.hpp linear_map_fit.hpp pairing.hpp
    random_stream.hpp significance.hpp subspace_overlap.hpp sweep_table.hpp sweep_warnings.hpp synthetic_dump.hpp wa_lqr_gains.hpp
    work_split.hpp
    pairwise_tables.hpp transfer_tables.hpp controller_verdicts.hpp contrast_flip_tables.hpp reach_verdicts.hpp threshold_fit.hpp
  PUBLIC_LIBRARIES wam_io wam_pca wam_svm
  PRIVATE_LIBRARIES fmt::fmt Threads::Threads Boost::headers
  LINK_ONLY fmt::fmt Threads::Threads)
