/* planners: to be written */
typedef int adp_placeholder_planners;
