/* The parity harness of the C kernel (runtime/tests/c_kernel.rs, scripts/edge_check.sh):
   reads points `vessel,x_m,t_s[,...]` (one per line, a header line first) from stdin and
   prints `vessel,x_m,t_s,u_m_s,p_pa,a_m2,q_m3_s` for each, evaluated in f64 or f32, or
   `error,CODE` where the kernel refuses the point; `summary SAMPLES` prints the clinical
   summary of both precisions; `time REPS` evaluates the points REPS times in each precision and
   prints the CPU time per point. Built with the kernel: cc -std=c99 harness.c hemopinn_model.c -lm */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hemopinn_model.h"

static int points(int f32)
{
    char line[512];
    if (fgets(line, sizeof line, stdin) == NULL) {
        return 1;
    }
    printf("vessel,x_m,t_s,u_m_s,p_pa,a_m2,q_m3_s\n");
    while (fgets(line, sizeof line, stdin) != NULL) {
        int vessel, rc;
        double x, t;
        if (sscanf(line, "%d,%lf,%lf", &vessel, &x, &t) != 3) {
            fprintf(stderr, "harness: bad line: %s", line);
            return 1;
        }
        if (f32) {
            struct hemopinn_fields_f32 f;
            rc = hemopinn_eval_f32(vessel, (float)x, (float)t, &f);
            if (rc == HEMOPINN_OK) {
                printf("%d,%.17g,%.17g,%.9g,%.9g,%.9g,%.9g\n", vessel, x, t, (double)f.u_m_s, (double)f.p_pa,
                       (double)f.a_m2, (double)f.q_m3_s);
            }
        } else {
            struct hemopinn_fields_f64 f;
            rc = hemopinn_eval_f64(vessel, x, t, &f);
            if (rc == HEMOPINN_OK) {
                printf("%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", vessel, x, t, f.u_m_s, f.p_pa, f.a_m2, f.q_m3_s);
            }
        }
        if (rc != HEMOPINN_OK) {
            printf("error,%d\n", rc);
        }
    }
    return 0;
}

/* Up to this many points are timed. */
#define TIMED_POINTS 65536

static int timing(int reps)
{
    static int vessels[TIMED_POINTS];
    static double xs[TIMED_POINTS], ts[TIMED_POINTS];
    char line[512];
    int n = 0, r, k;
    double sink = 0;
    clock_t start;
    if (reps < 1 || fgets(line, sizeof line, stdin) == NULL) {
        return 1;
    }
    while (n < TIMED_POINTS && fgets(line, sizeof line, stdin) != NULL) {
        if (sscanf(line, "%d,%lf,%lf", &vessels[n], &xs[n], &ts[n]) != 3) {
            fprintf(stderr, "harness: bad line: %s", line);
            return 1;
        }
        n++;
    }
    printf("precision,points,ns_per_point\n");
    start = clock();
    for (r = 0; r < reps; r++) {
        for (k = 0; k < n; k++) {
            struct hemopinn_fields_f64 f;
            if (hemopinn_eval_f64(vessels[k], xs[k], ts[k], &f) == HEMOPINN_OK) {
                sink += f.q_m3_s;
            }
        }
    }
    printf("f64,%d,%.1f\n", n, 1e9 * (double)(clock() - start) / CLOCKS_PER_SEC / ((double)n * reps));
    start = clock();
    for (r = 0; r < reps; r++) {
        for (k = 0; k < n; k++) {
            struct hemopinn_fields_f32 f;
            if (hemopinn_eval_f32(vessels[k], (float)xs[k], (float)ts[k], &f) == HEMOPINN_OK) {
                sink += (double)f.q_m3_s;
            }
        }
    }
    printf("f32,%d,%.1f\n", n, 1e9 * (double)(clock() - start) / CLOCKS_PER_SEC / ((double)n * reps));
    /* The sum keeps the evaluations from being optimised away. */
    return sink == sink ? 0 : 1;
}

#ifdef HEMOPINN_MIN_SUMMARY_SAMPLES
static int summary(int samples)
{
    struct hemopinn_summary_f64 d;
    struct hemopinn_summary_f32 s;
    int rd = hemopinn_summary_f64(samples, &d);
    int rs = hemopinn_summary_f32(samples, &s);
    if (rd != HEMOPINN_OK || rs != HEMOPINN_OK) {
        printf("error,%d,%d\n", rd, rs);
        return 0;
    }
    printf("precision,co_root_flow_l_min,sv_root_flow_ml,hr_bpm,central_sbp_mmhg,central_dbp_mmhg,"
           "central_map_mmhg,cuff_sbp_mmhg,cuff_dbp_mmhg,cuff_map_mmhg\n");
    printf("f64,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", d.co_root_flow_l_min, d.sv_root_flow_ml,
           d.hr_bpm, d.central_sbp_mmhg, d.central_dbp_mmhg, d.central_map_mmhg, d.cuff_sbp_mmhg, d.cuff_dbp_mmhg,
           d.cuff_map_mmhg);
    printf("f32,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", (double)s.co_root_flow_l_min,
           (double)s.sv_root_flow_ml, (double)s.hr_bpm, (double)s.central_sbp_mmhg, (double)s.central_dbp_mmhg,
           (double)s.central_map_mmhg, (double)s.cuff_sbp_mmhg, (double)s.cuff_dbp_mmhg, (double)s.cuff_map_mmhg);
    return 0;
}
#endif

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "f64") == 0) {
        return points(0);
    }
    if (argc == 2 && strcmp(argv[1], "f32") == 0) {
        return points(1);
    }
    if (argc == 3 && strcmp(argv[1], "time") == 0) {
        return timing(atoi(argv[2]));
    }
#ifdef HEMOPINN_MIN_SUMMARY_SAMPLES
    if (argc == 3 && strcmp(argv[1], "summary") == 0) {
        return summary(atoi(argv[2]));
    }
#endif
    fprintf(stderr, "usage: harness f64|f32|time REPS < points.csv | harness summary SAMPLES\n");
    return 2;
}
