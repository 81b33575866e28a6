/* The ScanGrid type of the binding (bind_scangrid.c), shared with bind_planner.c. */
#ifndef ADP_BIND_SCANGRID_H
#define ADP_BIND_SCANGRID_H
#include "bind_common.h"
#include "scangrid.h"

typedef struct {
    PyObject_HEAD
    adp_grid g;
    int readers; /* plans in progress that read this grid (GIL-protected) */
    int ready;
} ScanGridObject;

extern PyTypeObject adp_ScanGridType;

/* obj as a built ScanGrid, else NULL with TypeError (not a ScanGrid) or ValueError (not built) */
ScanGridObject *adp_as_built_grid(PyObject *obj);

/* Make the grid's distance field cover `reach` (m; INFINITY: all of it) before reading it;
 * 0, or -1 with RuntimeError when it would have to change under a plan reading it. */
int adp_grid_cover_for(ScanGridObject *self, double reach);

/* Add the ScanGrid type to the module; 0 or -1 with an exception set. */
int adp_bind_scangrid(PyObject *m);

#endif
