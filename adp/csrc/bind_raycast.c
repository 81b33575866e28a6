/* Binding of the raycast part of the core (to be written). */
#include "bind_common.h"

int adp_bind_raycast(PyObject *m) {
    (void)m;
    return 0;
}
