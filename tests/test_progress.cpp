// The progress line (cli/progress.hpp) as a pure function of the counts and the elapsed time.
#include <catch2/catch.hpp>

#include "cli/progress.hpp"

using wam::cli::compact_count;
using wam::cli::duration_text;
using wam::cli::progress_line;

TEST_CASE("progress: the line shows the bar, the counts with their unit, the rate and the time left", "[progress]") {
  CHECK(progress_line("basis", "rows", "all passes", 4230, 168000, 10.0) ==
        "basis [....................] 4230/168.0k rows (all passes), 423 rows/s, ETA 6m27s");
  CHECK(progress_line("separability", "cells", "", 30, 120, 3.0) ==
        "separability [#####...............] 30/120 cells, 10 cells/s, ETA 9s");
  CHECK(progress_line("pairwise", "cells", "", 60, 120, 1.5) == "pairwise [##########..........] 60/120 cells, 40 cells/s, ETA 2s");
}

TEST_CASE("progress: no rate and no ETA before anything is done or half a second has passed", "[progress]") {
  CHECK(progress_line("synth", "cells", "", 0, 50, 3.0) == "synth [....................] 0/50 cells, ETA ?");
  CHECK(progress_line("synth", "cells", "", 10, 50, 0.2) == "synth [####................] 10/50 cells, ETA ?");
}

TEST_CASE("progress: the finished line says how long it took", "[progress]") {
  CHECK(progress_line("basis", "rows", "", 120, 120, 75.4) == "basis [####################] 120/120 rows, 1.6 rows/s, done in 1m15s");
  CHECK(progress_line("basis", "rows", "", 5, 5, 0.1) == "basis [####################] 5/5 rows, done in 0s");
}

TEST_CASE("progress: counts, rates and durations in short forms", "[progress]") {
  CHECK(compact_count(0.5) == "0.5");
  CHECK(compact_count(350) == "350");
  CHECK(compact_count(999.4) == "999");
  CHECK(compact_count(999.6) == "1.0k");
  CHECK(compact_count(12345) == "12.3k");
  CHECK(compact_count(2.5e6) == "2.5M");
  CHECK(compact_count(999999) == "1.0M");
  CHECK(duration_text(7.2) == "7s");
  CHECK(duration_text(59.6) == "1m00s");
  CHECK(duration_text(125) == "2m05s");
  CHECK(duration_text(7500) == "2h05m");
  CHECK(duration_text(-1) == "?");
  CHECK(progress_line("x", "rows", "", 99999, 1234567, 1.0).find(" 99999/1.2M rows,") != std::string::npos);
}
