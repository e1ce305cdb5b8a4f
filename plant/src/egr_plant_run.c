/* The plant's own open-loop runner. Its own file so that it alone is built
 * with floating-point contraction (FMA): the model, its constants and the SIL
 * loop are built without, so a closed-loop run does the same arithmetic on
 * every build machine (see CMakeLists.txt). */
#include "egr_plant.h"

/* flatten: inline the whole period (plant and sensors) into the loop */
__attribute__((flatten)) int egr_plant_run_open_loop(const egr_plant_model_t *m, egr_plant_state_t *s, size_t n,
                            const double *duty, const double *TL_Nm, const egr_plant_record_t *rec)
{
    egr_plant_sensors_t sens;
    for (size_t k = 0; k < n; k++) {
        egr_plant_sense(m, s, &sens);
        if (rec) egr_plant_record(m, s, &sens, rec, k);
        egr_plant_step(m, s, duty[k], TL_Nm ? TL_Nm[k] : 0.0);
    }
    return EGR_PLANT_OK;
}
