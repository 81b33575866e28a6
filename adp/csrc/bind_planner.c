/* Binding of the planner part of the core (to be written). */
#include "bind_common.h"

int adp_bind_planner(PyObject *m) {
    (void)m;
    return 0;
}
