/// Compiled for each target only to measure the RAM a planner needs: the
/// caller-owned pb_planner_t (the core itself has no .data and no .bss).
#include "parablend/planner.h"

pb_planner_t pb_state_probe;
