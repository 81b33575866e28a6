/* The adp._core extension module: creates the module and lets each binding file register its
 * functions and types.  The numeric core lives in the files that do not include Python.h. */
#include "bind_common.h"

static struct PyModuleDef core_module = {
    PyModuleDef_HEAD_INIT, "adp._core",
    "C planner core of adp: schedules, rollouts, collision checking, costs, planners, A*, ray casting, the robot plant.",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__core(void) {
    PyObject *m = PyModule_Create(&core_module);
    if (m == NULL) return NULL;
    if (adp_bind_planner(m) < 0 || adp_bind_astar(m) < 0 || adp_bind_raycast(m) < 0 ||
        adp_bind_plant(m) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
