/* The compiled path of hybrid.simulate (backend="compiled"; hybrid/stepper.py drives it).

   One flow interval integrated by the Dormand-Prince 5(4) pair with scipy's RK45 rules (the
   tableau, select_initial_step, the error norm, SAFETY / MIN_FACTOR / MAX_FACTOR, the
   minimum step of 10 ulps of t, the quartic dense output Q = K^T P), written from scipy's
   scipy/integrate/_ivp/rk.py and common.py.  After every accepted step it calls the mode's
   per-step check (CasADi-generated C, hybrid.crossing.step_check); a step the check does
   not flag is handled here as hybrid/flows.py handles it (the check's previous state, the
   sample; on such a step no guard holds and no event expression changes sign, so neither the
   held-back transition nor the events' signs need more), and the loop goes on.  It
   returns to Python at the first step the check flags (or whose values are not all
   finite), when the buffer of samples is full, at the interval's end, and on failure: the
   scanner, the jumps and every decision stay in Python, on the same compiled functions.

   No library fits: scipy's steppers are Python, and CasADi's and SUNDIALS' integrators
   report at output times, without a call after each step, which the step check needs. */

#include <math.h>
#include <string.h>

typedef long long casadi_int; /* CasADi's generated code: casadi_int is long long int */
typedef int (*casadi_function)(const double **arg, double **res, casadi_int *iw, double *w, int mem);

enum { FINISHED = 0, EXAMINE = 1, FULL = 2, TOO_SMALL = 3, CRAWLING = 4 };

typedef struct {
    casadi_function flow, check, values, state;
    const double **arg;
    double **res;
    casadi_int *iw;
    double *w;
    double *z;        /* the run's buffer: z[0] = t, z[1..nc] = continuous states */
    double *prev;     /* [t_a, event_tol, rtol, atol, R_a (5m)] */
    double *current;  /* check output 0 (5m) */
    double *status;   /* check output 1 */
    double *g;        /* m: the relations' values (hybrid_root) */
    double *R;        /* 7m: the relations' full state (hybrid_crossing) */
    double *tols;     /* event_tol, rtol, atol */
    double *y, *f, *y_old, *K, *Q, *y_new, *scratch; /* n, n, n, 7n, 4n, n, n */
    double *ts, *ys, *qs; /* the buffer: capacity samples (qs: 4n each when store_dense) */
    int n, m, capacity, store_dense, count, crawling, crawl_steps;
    long long nfev, steps, steps_left; /* steps_left < 0: no budget */
    double t, t_old, h_abs, t_bound, rtol, atol, max_step, crawl; /* h_abs < 0: select_initial_step's */
    double bracket_a, bracket_b, xtol, root_rtol; /* the bracket hybrid_crossing searches, and its tolerances */
} Context;

static const double C_[6] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0};
static const double A_[6][5] = {
    {0, 0, 0, 0, 0},
    {1.0 / 5, 0, 0, 0, 0},
    {3.0 / 40, 9.0 / 40, 0, 0, 0},
    {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656}};
static const double B_[6] = {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84};
static const double E_[7] = {-71.0 / 57600, 0, 71.0 / 16695, -71.0 / 1920, 17253.0 / 339200, -22.0 / 525, 1.0 / 40};
static const double P_[7][4] = {
    {1, -8048581381.0 / 2820520608, 8663915743.0 / 2820520608, -12715105075.0 / 11282082432},
    {0, 0, 0, 0},
    {0, 131558114200.0 / 32700410799, -68118460800.0 / 10900136933, 87487479700.0 / 32700410799},
    {0, -1754552775.0 / 470086768, 14199869525.0 / 1410260304, -10690763975.0 / 1880347072},
    {0, 127303824393.0 / 49829197408, -318862633887.0 / 49829197408, 701980252875.0 / 199316789632},
    {0, -282668133.0 / 205662961, 2019193451.0 / 616988883, -1453857185.0 / 822651844},
    {0, 40617522.0 / 29380423, -110615467.0 / 29380423, 69997945.0 / 29380423}};
#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0

/* f = flow(t, y); a purely discrete automaton (no continuous state) integrates one dummy
   state whose rate is 0, as hybrid/flows.py does on scipy. */
static void evaluate_flow(Context *c, int nc, double t, const double *y, double *f) {
    c->nfev++;
    if (nc == 0) {
        f[0] = 0.0;
        return;
    }
    c->z[0] = t;
    memcpy(c->z + 1, y, sizeof(double) * nc);
    c->arg[0] = c->z;
    c->res[0] = f;
    c->flow(c->arg, c->res, c->iw, c->w, 0);
}

static double rms(const double *x, int n) {
    double s = 0.0;
    for (int i = 0; i < n; i++) s += x[i] * x[i];
    return sqrt(s) / sqrt((double)n);
}

/* scipy.integrate._ivp.common.select_initial_step with order 4 (RK45's error estimator). */
static double select_initial_step(Context *c, int nc) {
    int n = c->n;
    double interval = fabs(c->t_bound - c->t);
    if (interval == 0.0) return 0.0;
    double *scale = c->scratch, *y1 = c->y_new, *f1 = c->K;
    double d0 = 0.0, d1 = 0.0, d2 = 0.0, h0, h1;
    for (int i = 0; i < n; i++) scale[i] = c->atol + fabs(c->y[i]) * c->rtol;
    for (int i = 0; i < n; i++) { double a = c->y[i] / scale[i], b = c->f[i] / scale[i]; d0 += a * a; d1 += b * b; }
    d0 = sqrt(d0) / sqrt((double)n);
    d1 = sqrt(d1) / sqrt((double)n);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (interval < h0) h0 = interval;
    for (int i = 0; i < n; i++) y1[i] = c->y[i] + h0 * c->f[i];
    evaluate_flow(c, nc, c->t + h0, y1, f1);
    for (int i = 0; i < n; i++) { double d = (f1[i] - c->f[i]) / scale[i]; d2 += d * d; }
    d2 = sqrt(d2) / sqrt((double)n) / h0;
    if (d1 <= 1e-15 && d2 <= 1e-15) h1 = fmax(1e-6, h0 * 1e-3);
    else h1 = pow(0.01 / fmax(d1, d2), 1.0 / 5);
    double h = 100 * h0;
    if (h1 < h) h = h1;
    if (interval < h) h = interval;
    if (c->max_step < h) h = c->max_step;
    return h;
}

/* One accepted step from (t, y, f) (RungeKutta._step_impl); TOO_SMALL when the step
   would be shorter than 10 ulps of t. */
static int rk_step(Context *c, int nc) {
    int n = c->n;
    double t = c->t, *y = c->y, *K = c->K, *y_new = c->y_new, *stage = c->scratch;
    double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
    double h_abs = c->h_abs, h, t_new, error_norm;
    if (h_abs > c->max_step) h_abs = c->max_step;
    else if (h_abs < min_step) h_abs = min_step;
    int rejected = 0;
    for (;;) {
        if (h_abs < min_step) return TOO_SMALL;
        h = h_abs;
        t_new = t + h;
        if (t_new - c->t_bound > 0) t_new = c->t_bound;
        h = t_new - t;
        h_abs = fabs(h);
        memcpy(K, c->f, sizeof(double) * n);
        for (int s = 1; s < 6; s++) {
            for (int i = 0; i < n; i++) {
                double dy = 0.0;
                for (int r = 0; r < s; r++) dy += K[r * n + i] * A_[s][r];
                stage[i] = y[i] + dy * h;
            }
            evaluate_flow(c, nc, t + C_[s] * h, stage, K + s * n);
        }
        for (int i = 0; i < n; i++) {
            double dy = 0.0;
            for (int r = 0; r < 6; r++) dy += K[r * n + i] * B_[r];
            y_new[i] = y[i] + h * dy;
        }
        evaluate_flow(c, nc, t + h, y_new, K + 6 * n);
        double s2 = 0.0;
        for (int i = 0; i < n; i++) {
            double e = 0.0;
            for (int r = 0; r < 7; r++) e += K[r * n + i] * E_[r];
            double scale = c->atol + fmax(fabs(y[i]), fabs(y_new[i])) * c->rtol;
            double q = e * h / scale;
            s2 += q * q;
        }
        error_norm = sqrt(s2) / sqrt((double)n);
        if (error_norm < 1) {
            double factor = error_norm == 0 ? MAX_FACTOR : fmin(MAX_FACTOR, SAFETY * pow(error_norm, -0.2));
            if (rejected && factor > 1) factor = 1;
            h_abs *= factor;
            break;
        }
        /* a NaN error norm rejects the step, as in scipy (max(0.2, nan) is 0.2 there) */
        double shrink = SAFETY * pow(error_norm, -0.2);
        h_abs *= (shrink > MIN_FACTOR) ? shrink : MIN_FACTOR;
        rejected = 1;
    }
    memcpy(c->y_old, y, sizeof(double) * n);
    c->t_old = t;
    c->t = t_new;
    memcpy(y, y_new, sizeof(double) * n);
    memcpy(c->f, K + 6 * n, sizeof(double) * n);
    c->h_abs = h_abs;
    return -1;
}

/* The dense output's coefficients of the last step into out (n x 4, row-major), for the samples'
   interpolants (a flagged step's, which decisions read, are scipy's own product: hybrid.stepper). */
static void dense_coefficients(const Context *c, double *out) {
    int n = c->n;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < 4; k++) {
            double q = 0.0;
            for (int r = 0; r < 7; r++) q += c->K[r * n + i] * P_[r][k];
            out[i * 4 + k] = q;
        }
}


/* Integrate until a step needs Python (EXAMINE: the check flagged it, or its sum is not
   finite, or it would exhaust the step budget), the buffer is full, t_bound, or a failure. */
int hybrid_flow(Context *c, int nc) {
    int m = c->m, n = c->n;
    c->count = 0;
    if (c->h_abs < 0) c->h_abs = select_initial_step(c, nc);
    while (c->count < c->capacity) {
        int code = rk_step(c, nc);
        if (code == TOO_SMALL) return TOO_SMALL;
        c->steps++;
        int running = c->t < c->t_bound;
        if (c->t - c->t_old < c->crawl && running) {
            if (++c->crawling >= c->crawl_steps) return CRAWLING;
        } else {
            c->crawling = 0;
        }
        if (c->steps_left >= 0 && c->steps > c->steps_left) return EXAMINE;
        if (m) {
            c->z[0] = c->t;
            memcpy(c->z + 1, c->y, sizeof(double) * nc);
            c->arg[0] = c->z;
            c->arg[1] = c->prev;
            c->res[0] = c->current;
            c->res[1] = c->status;
            c->check(c->arg, c->res, c->iw, c->w, 0);
            if (c->status[0] != 0.0 || !isfinite(c->status[1])) return EXAMINE;
            c->prev[0] = c->t;
            memcpy(c->prev + 4, c->current, sizeof(double) * 5 * m);
        }
        /* (a state that is not finite never gets here: its error norm is not below 1, the step is
           rejected until it is too small) */
        c->ts[c->count] = c->t;
        memcpy(c->ys + (long long)c->count * nc, c->y, sizeof(double) * nc);
        if (c->store_dense) dense_coefficients(c, c->qs + (long long)c->count * 4 * n);
        c->count++;
        if (!running) return FINISHED;
    }
    return FULL;
}

/* The state at t on the dense output of the last step (Q as hybrid.stepper wrote it), into z. */
static void dense_state(Context *c, int nc, double t) {
    double h = c->t - c->t_old, x = (t - c->t_old) / h;
    double p1 = x, p2 = x * x, p3 = p2 * x, p4 = p3 * x;
    for (int i = 0; i < nc; i++) {
        const double *q = c->Q + 4 * i;
        c->scratch[i] = h * (q[0] * p1 + q[1] * p2 + q[2] * p3 + q[3] * p4) + c->y_old[i];
    }
    c->z[0] = t;
    memcpy(c->z + 1, c->scratch, sizeof(double) * nc);
}

/* Relation k's value at t (the values alone: Brent's iterations). */
static double relation_value(Context *c, int nc, int k, double t) {
    dense_state(c, nc, t);
    c->arg[0] = c->z;
    c->res[0] = c->g;
    c->values(c->arg, c->res, c->iw, c->w, 0);
    return c->g[k];
}

/* Relation k's value at t from the full relation state (what the decisions read). */
static double state_value(Context *c, int nc, int k, double t) {
    dense_state(c, nc, t);
    c->arg[0] = c->z;
    c->arg[1] = c->tols;
    c->res[0] = c->R;
    c->state(c->arg, c->res, c->iw, c->w, 0);
    return c->R[k];
}

static int beyond(Context *c, int nc, int k, double t, double side) {
    double value = state_value(c, nc, k, t);
    return value == 0.0 || (value > 0 ? 1.0 : -1.0) == side;
}

/* A zero of relation k in [a, b] (fa, fb: its values there, of opposite signs) on the dense
   output of the last step (Q written by hybrid.stepper first): Brent's method (R. P. Brent, Algorithms for
   Minimization without Derivatives, 1973, ch. 4), stopping as scipy's brentq does, when the
   bracket is within xtol + rtol |b| or a value is 0. */
static double hybrid_root(Context *c, int nc, int k, double a, double b, double fa, double fb, double xtol, double rtol) {
    double other = a, f_other = fa, d = b - a, e = d;
    for (int iteration = 0; iteration < 100; iteration++) {
        if ((fb > 0 && f_other > 0) || (fb < 0 && f_other < 0)) {
            other = a; f_other = fa; d = e = b - a;
        }
        if (fabs(f_other) < fabs(fb)) {
            a = b; b = other; other = a;
            fa = fb; fb = f_other; f_other = fa;
        }
        double tol = 0.5 * (xtol + rtol * fabs(b)), half = 0.5 * (other - b);
        if (fabs(half) <= tol || fb == 0.0) return b;
        if (fabs(e) < tol || fabs(fa) <= fabs(fb)) {
            d = e = half; /* bisection */
        } else {
            double s = fb / fa, p, q;
            if (a == other) { /* secant */
                p = 2 * half * s;
                q = 1 - s;
            } else { /* inverse quadratic interpolation */
                double qa = fa / f_other, r = fb / f_other;
                p = s * (2 * half * qa * (qa - r) - (b - a) * (r - 1));
                q = (qa - 1) * (r - 1) * (s - 1);
            }
            if (p > 0) q = -q; else p = -p;
            if (2 * p < fmin(3 * half * q - fabs(tol * q), fabs(e * q))) {
                e = d;
                d = p / q;
            } else {
                d = e = half;
            }
        }
        a = b;
        fa = fb;
        b += fabs(d) > tol ? d : (half > 0 ? tol : -tol);
        fb = relation_value(c, nc, k, b);
    }
    return b;
}

/* A crossing of relation k in [a, b] (the context's bracket) as hybrid.locate.Scanner.locate takes it: Brent's zero,
   then the first time from it towards b with the sign ``side`` of b (locate.far_side: brentq
   may stop on either side), then moved back to the first such float after ``near``
   (locate.first_far).  The state there is left in ``scratch``, its relation state in ``R``. */
double hybrid_crossing(Context *c, int nc, int k, double fa, double fb, double side) {
    double a = c->bracket_a, b = c->bracket_b, xtol = c->xtol;
    double root = hybrid_root(c, nc, k, a, b, fa, fb, xtol, c->root_rtol);
    /* far_side */
    if (!beyond(c, nc, k, root, side)) {
        double step = fmax(nextafter(fabs(root), INFINITY) - fabs(root), 5e-324), candidate = root;
        while (candidate < b) {
            candidate = fmin(root + step, b);
            if (beyond(c, nc, k, candidate, side)) break;
            step *= 2.0;
        }
        root = candidate < b ? candidate : b;
    }
    /* first_far */
    double near = fmax(a, root - xtol - 8.0 * 2.220446049250313e-16 * fabs(root));
    double probe = nextafter(root, near);
    if (!(probe <= near || !beyond(c, nc, k, probe, side) || beyond(c, nc, k, near, side))) {
        double hi = probe;
        for (;;) {
            double middle = 0.5 * (near + hi);
            if (middle <= near || middle >= hi) break;
            if (beyond(c, nc, k, middle, side)) hi = middle;
            else near = middle;
        }
        root = hi;
    }
    /* the state and the full relation state at the crossing, which the decisions read */
    state_value(c, nc, k, root);
    return root;
}
