/* Binding of the astar part of the core (to be written). */
#include "bind_common.h"

int adp_bind_astar(PyObject *m) {
    (void)m;
    return 0;
}
