/*
 * synth_report.c: DIR/report.md for a synthesized or evaluated device linkage
 * (pf_syn_write_report, pf_synth.h): a plain verdict first (feasible, tracks its mapped
 * scenario or not, the advised relaxation when infeasible), the placement, dimensions
 * like the paper's Table 1 with the variables that sit on a bound, what the device does
 * (sweep, force ratio, loop gain, tendon travel, peak force, force direction, posture),
 * the constraint margins, a drawing of the linkage at three alpha_1 over the implied
 * finger posture with the workspace boundary and the hand half-plane, curves over the
 * working range, and the verifying closed-loop simulation of the mapped reference
 * scenario (F and F_ref against time and against alpha_1). Assumes one thread (PLplot,
 * see pf_report.h).
 */
#include "synth_internal.h"
#include "pf_math.h"
#include "pf_report.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NS 81

static void add_verdict(pf_report *r, const pf_syn_problem *prob, const pf_syn_eval *ev,
                        const pf_syn_result *res, double rmse_sim) {
  int tracks = isfinite(rmse_sim) && rmse_sim <= ev->rmse_target_N;
  if (!ev->feasible)
    pf_report_warning(r, "INFEASIBLE: this design violates constraint '%s' (margin %.4g %s); "
                         "see the margins below.",
                      pf_syn_con_name(ev->worst), ev->margin[ev->worst] / pf_syn_con_scale(ev->worst),
                      pf_syn_con_unit(ev->worst));
  if (res && res->relax.found) {
    char adv[256];
    pf_syn_relax_text(res, adv, sizeof adv);
    pf_report_para(r, "**Advice:** %s (checked: that design meets every other constraint).", adv);
  } else if (res && !ev->feasible) {
    pf_report_para(r, "No single relaxation (one constraint dropped, or one bound the design "
                      "sits on widened by a quarter of its range) was found that makes a design "
                      "feasible.");
  }
  if (isfinite(rmse_sim))
    pf_report_para(r, "**Tracking: the design %s.** Closed-loop simulation of the reference "
                      "free motion mapped onto its working range: RMSE of F - F_ref %.3f N, "
                      "against %.3f N for the reference device on its own scenario%s.",
                   tracks ? "tracks its mapped scenario at least as well as the reference device"
                          : "does NOT track as well as the reference device",
                   rmse_sim, ev->rmse_target_N,
                   isfinite(prob->rmse_target_N) ? " (target given)" : "");
  else
    pf_report_warning(r, "the verifying simulation could not be run; tracking is unverified.");
}

static void add_dimensions(pf_report *r, const pf_params *p, const pf_syn_result *res) {
  pf_report_heading(r, 2, "Dimensions (like the paper's Table 1)");
  static const char *const hd[4] = {"parameter", "value", "unit", "bound"};
  pf_table *t = pf_table_create(4, hd);
  struct { const char *n; double v, sc; const char *u; int var; } dims[] = {
      {"l1", p->linkage.l1, 1e-3, "mm", PF_SYN_L1}, {"l2", p->linkage.l2, 1e-3, "mm", PF_SYN_L2},
      {"d2", p->linkage.d2, 1e-3, "mm", PF_SYN_D2}, {"g2", p->linkage.g2, 1e-3, "mm", -1},
      {"h2", p->linkage.h2, 1e-3, "mm", PF_SYN_H2}, {"l4", p->linkage.l4, 1e-3, "mm", PF_SYN_L4},
      {"l5max", p->linkage.l5max, 1e-3, "mm", -1}, {"h0", p->linkage.h0, 1e-3, "mm", PF_SYN_H0},
      {"hx", p->linkage.hx, 1e-3, "mm", -1}, {"hx1", p->linkage.hx1, 1e-3, "mm", PF_SYN_HX1},
      {"alpha_min", p->linkage.alpha_min, PF_RAD_PER_DEG, "deg", PF_SYN_AMIN},
      {"alpha_max", p->linkage.alpha_max, PF_RAD_PER_DEG, "deg", PF_SYN_ASPAN},
      {"K_obj (mapped)", p->object.K_obj, 1.0, "N/rad", -1},
      {"alpha_contact (mapped)", p->object.alpha_contact, PF_RAD_PER_DEG, "deg", -1}};
  int nb = 0;
  for (size_t i = 0; i < sizeof dims / sizeof dims[0]; i++) {
    char v[64];
    snprintf(v, sizeof v, "%.3f", dims[i].v / dims[i].sc);
    int ob = res && dims[i].var >= 0 ? res->on_bound[dims[i].var] : 0;
    nb += ob != 0;
    const char *row[4] = {dims[i].n, v, dims[i].u, ob < 0 ? "ON LOWER BOUND" : ob > 0 ? "ON UPPER BOUND" : ""};
    pf_table_add_row_str(t, row);
  }
  pf_report_table(r, t);
  pf_table_destroy(t);
  if (nb)
    pf_report_para(r, "A variable on its bound (alpha_max: the span alpha_max - alpha_min) is "
                      "held there by the bound, not by the physics: widen it with `--bound` if "
                      "the bound is not a real limit of the device.");
}

/* What a quantity the evaluation could not compute (NaN, see pf_syn_eval) prints as. */
static void na_text(const pf_syn_eval *ev, char *b, size_t n) {
  if (ev->nassembled == 0) snprintf(b, n, "n/a (does not assemble)");
  else snprintf(b, n, "n/a (assembles at %d of %d samples)", ev->nassembled, ev->n);
}

/* A table cell: printf(fmt, ...) when ok, else the n/a text. */
static void cell(char *b, size_t n, const pf_syn_eval *ev, int ok, const char *fmt, ...)
    PF_REPORT_PRINTF(5, 6);
static void cell(char *b, size_t n, const pf_syn_eval *ev, int ok, const char *fmt, ...) {
  if (!ok) {
    na_text(ev, b, n);
    return;
  }
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(b, n, fmt, ap);
  va_end(ap);
}

/* Said once, before the numbers: why some are n/a and what the others cover. */
static void add_assembly_note(pf_report *r, const pf_params *p, const pf_syn_eval *ev) {
  if (ev->nassembled == ev->n) return;
  const double a0 = p->linkage.alpha_min / PF_RAD_PER_DEG, a1 = p->linkage.alpha_max / PF_RAD_PER_DEG;
  if (ev->nassembled == 0)
    pf_report_warning(r, "The linkage does not assemble at any of the %d samples of its working "
                         "range %.2f..%.2f deg (assembly margin %.4g mm: the distance |A - O2| is "
                         "outside [|l1 - c|, l1 + c], c = sqrt(l2^2 + h2^2)). Nothing that depends "
                         "on a pose could be computed: those quantities and margins are n/a, not "
                         "0. Check l1, l2, h2, l4, h0 and linkage.assembly.",
                      ev->n, a0, a1, ev->margin[PF_SYN_C_ASSEMBLY] * 1e3);
  else
    pf_report_warning(r, "The linkage assembles at only %d of the %d samples of its working range "
                         "%.2f..%.2f deg (assembly margin %.4g mm). The figures below cover the "
                         "assembled samples only; the tracking prediction needs the whole range "
                         "and is n/a%s.",
                      ev->nassembled, ev->n, a0, a1, ev->margin[PF_SYN_C_ASSEMBLY] * 1e3,
                      ev->nassembled < 2 ? ", as is everything that needs two poses" : "");
}

static void add_performance(pf_report *r, const pf_syn_eval *ev, double rmse_sim) {
  pf_report_heading(r, 2, "What the device does");
  static const char *const hd[3] = {"quantity", "value", "meaning"};
  pf_table *t = pf_table_create(3, hd);
  char b[10][64];
  const size_t n = sizeof b[0];
  cell(b[0], n, ev, isfinite(ev->sweep_rad), "%.2f deg", ev->sweep_rad / PF_RAD_PER_DEG);
  cell(b[1], n, ev, isfinite(ev->kF_min), "%.3f .. %.3f", ev->kF_min, ev->kF_max);
  cell(b[2], n, ev, isfinite(ev->gain_min), "%.2f .. %.2f", ev->gain_min, ev->gain_max);
  cell(b[3], n, ev, isfinite(ev->travel_m), "%.2f mm", ev->travel_m * 1e3);
  cell(b[4], n, ev, isfinite(ev->Fmax_peak), "%.1f N", ev->Fmax_peak);
  cell(b[5], n, ev, isfinite(ev->dir_max), "%.1f deg", ev->dir_max / PF_RAD_PER_DEG);
  cell(b[6], n, ev, isfinite(ev->qm_range[0]), "%.1f .. %.1f / %.1f .. %.1f deg",
       ev->qm_range[0] / PF_RAD_PER_DEG, ev->qm_range[1] / PF_RAD_PER_DEG,
       ev->qp_range[0] / PF_RAD_PER_DEG, ev->qp_range[1] / PF_RAD_PER_DEG);
  cell(b[7], n, ev, isfinite(ev->rmse_pred_N), "%.3f N", ev->rmse_pred_N);
  snprintf(b[8], n, isfinite(rmse_sim) ? "%.3f N" : "not run", rmse_sim);
  snprintf(b[9], n, "%.3f N", ev->rmse_target_N);
  const char *rows[10][3] = {
      {"swept angle of P about O", b[0], "how far the finger moves (objective)"},
      {"force ratio kF = dF/dF_x", b[1], "fingertip force per newton of tendon tension"},
      {"static loop gain Kp K_V dF/dp", b[2], "sets the steady error of P control, e = e0/(1+L)"},
      {"tendon travel", b[3], "l5(alpha_max) - l5(alpha_min)"},
      {"peak force at p_max", b[4], "strongest object the device can render"},
      {"force direction vs P's path", b[5], "largest angle between n2 and dP/dalpha_1"},
      {"implied posture MCP / PIP", b[6], "finger joint angles over the range"},
      {"tracking RMSE, predicted", b[7], "steady force loop on the mapped scenario"},
      {"tracking RMSE, simulated", b[8], "closed-loop simulation (the verdict)"},
      {"tracking target", b[9], "the reference device on its own scenario"}};
  for (int i = 0; i < 10; i++) pf_table_add_row_str(t, rows[i]);
  pf_report_table(r, t);
  pf_table_destroy(t);
}

static void add_margins(pf_report *r, const pf_syn_problem *prob, const pf_syn_eval *ev) {
  pf_report_heading(r, 2, "Constraint margins (>= 0 satisfied)");
  static const char *const hm[5] = {"constraint", "margin", "unit", "status", "definition"};
  pf_table *t = pf_table_create(5, hm);
  for (int k = 0; k < PF_SYN_NCON; k++) {
    char v[64];
    const int have = isfinite(ev->margin[k]);
    cell(v, sizeof v, ev, have, "%.4g", ev->margin[k] / pf_syn_con_scale(k));
    const char *stt = !ev->enforced[k] ? "not enforced" : !have ? "not computed (counts as violated)"
                      : ev->margin[k] >= 0 ? "ok" : "VIOLATED";
    const char *row[5] = {pf_syn_con_name(k), v, pf_syn_con_unit(k), stt, pf_syn_con_doc(k)};
    pf_table_add_row_str(t, row);
  }
  pf_report_table(r, t);
  pf_table_destroy(t);
  char site[160], absp[96];
  cell(site, sizeof site, ev, ev->interf_seg >= 0, "%s / %s phalanx at alpha_1 = %.2f deg",
       pf_syn_link_name(ev->interf_seg), pf_syn_phalanx_name(ev->interf_phal),
       ev->interf_a1 / PF_RAD_PER_DEG);
  cell(absp, sizeof absp, ev, isfinite(ev->absP_min), "from %.2f to %.2f mm",
       ev->absP_min * 1e3, ev->absP_max * 1e3);
  pf_report_bullet(r, "interference (%s): finger radius %.1f mm, clearance %.1f mm; closest "
                      "pair %s",
                   prob->placement == PF_SYN_PLACE_SAGITTAL ? "enforced: sagittal placement"
                                                            : "reported only: lateral placement",
                   prob->finger_radius_m * 1e3, prob->interf_clear_m * 1e3, site);
  pf_report_bullet(r, "|P| %s (finger reach %.2f mm); assembled at %d of %d samples; branch "
                      "check %s", absp, ev->reach_m * 1e3, ev->nassembled, ev->n,
                   ev->branch_ok ? "continuous (no toggle)" : "FAILED");
  if (isfinite(ev->path_rms_m))
    pf_report_bullet(r, "ordered RMS distance to the target path: %.3f mm", ev->path_rms_m * 1e3);
}

/* The drawing: W, P's path, the hand half-plane, the linkage and the implied finger at
 * three positions. */
static void add_drawing(pf_report *r, const pf_syn_problem *prob, const pf_params *p,
                        const pf_syn_sample *s) {
  const pf_finger *f = &prob->finger;
  double bnd[8 * 64], bx[4 * 64], by[4 * 64], px[NS], py[NS], tx[64], ty[64];
  pf_finger_boundary(f, 64, bnd, NULL);
  for (int i = 0; i < 4 * 64; i++) { bx[i] = bnd[2 * i] * 1e3; by[i] = bnd[2 * i + 1] * 1e3; }
  for (int i = 0; i < NS; i++) { px[i] = s[i].ok ? s[i].P[0] * 1e3 : NAN; py[i] = s[i].ok ? s[i].P[1] * 1e3 : NAN; }
  int nt = 0;
  if (prob->objective == PF_SYN_OBJ_PATH && prob->path_npts <= 64) {
    double xy[128];
    if (pf_syn_path_targets(prob, xy, NULL) == PF_OK)
      for (nt = 0; nt < prob->path_npts; nt++) { tx[nt] = xy[2 * nt] * 1e3; ty[nt] = xy[2 * nt + 1] * 1e3; }
  }
  /* three poses (both ends and the middle of the range): more overlap into a tangle */
  enum { NPOS = 3 };
  double lx[NPOS][8], ly[NPOS][8], fx[NPOS][4], fy[NPOS][4];
  pf_polyline pl[4 + 2 * NPOS];
  int npl = 0;
  pl[npl++] = (pf_polyline){"workspace W", 4 * 64, bx, by, 8, 1.0, 1};
  /* the poses at the first, middle and last assembled sample (the ends and the middle
   * of the range when it all assembles) */
  int ia[NS], na = 0;
  for (int i = 0; i < NS; i++)
    if (s[i].ok) ia[na++] = i;
  if (na > 0) pl[npl++] = (pf_polyline){"path of the holder P", NS, px, py, 4, 2.0, 0};
  if (nt) pl[npl++] = (pf_polyline){"target path", nt, tx, ty, 3, 1.5, 0};
  /* the hand half-plane's boundary line through its foot point, over the finger's reach */
  double hn[2] = {cos(prob->hand_angle_rad), sin(prob->hand_angle_rad)}, ho = prob->hand_offset_m * 1e3;
  double R = na > 0 ? 1e3 * hypot(s[ia[0]].P[0], s[ia[0]].P[1]) : 80.0;
  double hx[2] = {ho * hn[0] + 0.3 * R * hn[1], ho * hn[0] - 1.1 * R * hn[1]};
  double hy[2] = {ho * hn[1] - 0.3 * R * hn[0], ho * hn[1] + 1.1 * R * hn[0]};
  pl[npl++] = (pf_polyline){"hand boundary (links stay on the finger's side)", 2, hx, hy, 10, 1.5, 0};
  const pf_syn_sample *mid = NULL;
  for (int k = 0; k < NPOS && na > 0; k++) {
    const pf_syn_sample *q = &s[ia[k * (na - 1) / (NPOS - 1)]];
    if (k > 0 && q == &s[ia[(k - 1) * (na - 1) / (NPOS - 1)]]) continue; /* one pose */
    if (k == NPOS / 2) mid = q;
    /* the finger first (pale, wide: a body), the links over it (the middle pose bold) */
    double J[4][2];
    syn_finger_joints(f, q->qm, q->qp, J);
    for (int j = 0; j < 4; j++) { fx[k][j] = J[j][0] * 1e3; fy[k][j] = J[j][1] * 1e3; }
    pl[npl++] = (pf_polyline){"finger (implied posture)", 4, fx[k], fy[k], PF_COLOR_PALE, 9.0, 0};
    double pts[8][2] = {{0, 0}, {q->A[0], q->A[1]}, {q->B[0], q->B[1]}, {q->O2[0], q->O2[1]},
                        {NAN, NAN}, {q->B[0], q->B[1]}, {q->P[0], q->P[1]}, {q->X1[0], q->X1[1]}};
    for (int j = 0; j < 8; j++) { lx[k][j] = pts[j][0] * 1e3; ly[k][j] = pts[j][1] * 1e3; }
    pl[npl++] = (pf_polyline){prob->placement == PF_SYN_PLACE_LATERAL
                                  ? "linkage at both ends and the middle of the range (beside the finger)"
                                  : "linkage at both ends and the middle of the range",
                              8, lx[k], ly[k], 1, k == NPOS / 2 ? 2.5 : 1.0, 0};
  }
  /* hinges and link names on the middle pose */
  enum { NMK = 10 };
  pf_marker mk[NMK];
  int nmk = 0;
  mk[nmk++] = (pf_marker){0, 0, PF_MARK_DOT, "O (MCP, rocker hinge)", 11};
  mk[nmk++] = (pf_marker){0, p->linkage.h0 * 1e3, PF_MARK_DOT, "O2", 11};
  if (na > 0) /* at the last assembled pose */
    mk[nmk++] = (pf_marker){s[ia[na - 1]].P[0] * 1e3, s[ia[na - 1]].P[1] * 1e3, PF_MARK_SQUARE, "holder P", 4};
  if (mid) {
    const double A[2] = {mid->A[0] * 1e3, mid->A[1] * 1e3}, B[2] = {mid->B[0] * 1e3, mid->B[1] * 1e3};
    const double O2[2] = {mid->O2[0] * 1e3, mid->O2[1] * 1e3}, P[2] = {mid->P[0] * 1e3, mid->P[1] * 1e3};
    mk[nmk++] = (pf_marker){A[0], A[1], PF_MARK_DOT, "A", 11};
    mk[nmk++] = (pf_marker){B[0], B[1], PF_MARK_DOT, "B", 11};
    mk[nmk++] = (pf_marker){mid->X1[0] * 1e3, mid->X1[1] * 1e3, PF_MARK_DOT, "X1", 11};
    /* names 3/4 of the way from the fixed hinges (links that cross meet mid-way) */
    mk[nmk++] = (pf_marker){0.75 * A[0], 0.75 * A[1], PF_MARK_TEXT, "l4", 11};
    mk[nmk++] = (pf_marker){O2[0] + 0.75 * (B[0] - O2[0]), O2[1] + 0.75 * (B[1] - O2[1]), PF_MARK_TEXT, "l1", 11};
    mk[nmk++] = (pf_marker){(A[0] + B[0]) / 2, (A[1] + B[1]) / 2, PF_MARK_TEXT, "l2", 11};
    /* d2 is the stretch from the foot of A (l2 from B) to P: its middle, not the middle of
     * B-P, which is A itself when h2 ~ 0 and l2 ~ d2 (the names then covered the hinge) */
    const double fr = (p->linkage.l2 + 0.5 * p->linkage.d2) / (p->linkage.l2 + p->linkage.d2);
    if (isfinite(fr))
      mk[nmk++] = (pf_marker){B[0] + fr * (P[0] - B[0]), B[1] + fr * (P[1] - B[1]), PF_MARK_TEXT, "d2", 11};
  }
  pf_plot_spec sp;
  pf_plot_spec_init(&sp, "linkage");
  sp.title = "Linkage over the finger (labels on the middle pose)";
  sp.xlabel = "x (mm)";
  sp.ylabel = "y (mm), palm side up";
  pf_report_heading(r, 2, "Drawing");
  pf_report_para(r, "The linkage at both ends of the working range and in its middle (bold, "
                    "labelled): the rocker l4 turns about O (its angle is alpha_1), link l1 "
                    "about O2; the coupler joins A and B and carries the holder P at l2 + d2 "
                    "from B and the tendon attachment X1. The finger, in its implied posture at "
                    "the same three positions, is drawn in grey underneath.");
  if (na < NS)
    pf_report_para(r, "%s", na == 0 ? "The linkage assembles nowhere in its working range: "
                                      "only the fixed hinges are drawn."
                                    : "Only part of the working range assembles: the poses "
                                      "drawn are the first, middle and last assembled ones.");
  pf_report_para(r, "%s",
                 prob->placement == PF_SYN_PLACE_LATERAL
                     ? "Lateral placement: the links work in a plane beside the finger (drawn "
                       "here projected onto the finger's plane); only the holder P, on the "
                       "fingertip pad, meets the finger. Overlaps with the finger in the "
                       "drawing are not contacts. The links stay on the finger's side of the "
                       "hand boundary."
                     : "Sagittal placement: the links lie in the finger's plane and keep the "
                       "interference clearance from every phalanx over the range.");
  pf_report_plot_drawing(r, &sp, pl, npl, mk, nmk, NULL);
}

static void add_curves(pf_report *r, const pf_syn_sample *s) {
  double ax[NS], y[7][NS];
  for (int i = 0; i < NS; i++) {
    ax[i] = s[i].a1 / PF_RAD_PER_DEG;
    double v[7] = {s[i].mu / PF_RAD_PER_DEG, s[i].l5 * 1e3, s[i].kF, s[i].gain, s[i].Fmax, s[i].dir / PF_RAD_PER_DEG,
                   s[i].sd * 1e3};
    for (int k = 0; k < 7; k++) y[k][i] = s[i].ok ? v[k] : NAN;
  }
  static const char *const nm[7] = {"transmission", "tendon", "force_ratio", "loop_gain",
                                    "force_max", "force_direction", "workspace_distance"};
  static const char *const ti[7] = {
      "Transmission angle at B", "Tendon length", "Force ratio kF = dF/dF_x",
      "Static loop gain Kp K_V dF/dp at half the valve's range",
      "Fingertip force at the available pressure", "Angle between the force n2 and P's path",
      "Signed distance of P to the workspace boundary (< 0 inside)"};
  static const char *const yl[7] = {"mu (deg)", "l5 (mm)", "kF (N/N)", "L (-)", "F_max (N)",
                                    "angle (deg)", "sd (mm)"};
  pf_report_heading(r, 2, "Over the working range");
  int nok = 0;
  for (int i = 0; i < NS; i++) nok += s[i].ok;
  if (nok < 2) { /* empty axes would look like a plot of nothing happening */
    pf_report_para(r, "No curves: the linkage assembles at %d of the %d samples of its working "
                      "range, so there is nothing to plot.", nok, NS);
    return;
  }
  for (int k = 0; k < 7; k++) {
    pf_series se = {nm[k], NS, ax, y[k], PF_STYLE_LINE, 1};
    pf_report_plot_lines(r, nm[k], ti[k], "alpha_1 (deg)", yl[k], &se, 1, NULL);
  }
}

/* The verifying simulation; returns its RMSE (NaN if it failed). files: the saved
 * parameter file and mapped input that reproduce it ({NULL, NULL}: none written). */
static double add_simulation(pf_report *r, const pf_syn_problem *prob, const pf_params *p,
                             const char *const files[2]) {
  pf_error err;
  pf_sim *sim = pf_sim_create(PF_SYN_REF_N, &err);
  double rmse = NAN;
  pf_report_heading(r, 2, "Verifying closed-loop simulation of the mapped scenario");
  int st = sim ? pf_syn_simulate_mapped(&prob->base, p, sim, &rmse, &err) : PF_ERR_NOMEM;
  if (st) {
    pf_report_warning(r, "the simulation failed: %s", sim ? err.msg : "out of memory");
    pf_sim_destroy(sim);
    return NAN;
  }
  const pf_trace *tr = pf_sim_trace(sim);
  double sb = prob->base.linkage.alpha_max - prob->base.linkage.alpha_min;
  double sc = (p->linkage.alpha_max - p->linkage.alpha_min) / sb;
  pf_report_para(r, "Input: the reference free motion a1(t) = 32.5 deg - 17.5 deg cos(2 pi t / "
                    "4 s), 0-8 s at 1 kHz, for the reference range %.1f..%.1f deg, mapped "
                    "linearly onto this design's %.2f..%.2f deg (scale %.3f); the object is "
                    "mapped the same way (alpha_contact %.2f deg, K_obj %.3f N/rad), so F_ref(t) "
                    "is the same in newtons. RMSE of F - F_ref: %.3f N.",
                 prob->base.linkage.alpha_min / PF_RAD_PER_DEG, prob->base.linkage.alpha_max / PF_RAD_PER_DEG,
                 p->linkage.alpha_min / PF_RAD_PER_DEG, p->linkage.alpha_max / PF_RAD_PER_DEG, sc,
                 p->object.alpha_contact / PF_RAD_PER_DEG, p->object.K_obj, rmse);
  if (files && files[0] && files[1])
    pf_report_para(r, "`pamfinger simulate --params %s --input %s --output TRACE.csv` reproduces it.",
                   files[0], files[1]);
  pf_series ser[2] = {{"F", tr->n, tr->time_s, tr->F_N, PF_STYLE_LINE, 1},
                      {"F_ref", tr->n, tr->time_s, tr->Fref_N, PF_STYLE_LINE, 2}};
  pf_report_plot_lines(r, "sim_force", "Fingertip force on the mapped scenario", "t (s)",
                       "F (N)", ser, 2, NULL);
  double *adeg = malloc(sizeof(double) * tr->n);
  if (adeg) {
    for (size_t i = 0; i < tr->n; i++) adeg[i] = tr->alpha1_rad[i] / PF_RAD_PER_DEG;
    pf_series sa[2] = {{"F", tr->n, adeg, tr->F_N, PF_STYLE_LINE, 1},
                       {"F_ref", tr->n, adeg, tr->Fref_N, PF_STYLE_LINE, 2}};
    pf_report_plot_lines(r, "sim_force_alpha", "Fingertip force against alpha_1",
                         "alpha_1 (deg)", "F (N)", sa, 2, NULL);
    free(adeg);
  }
  pf_sim_destroy(sim);
  return rmse;
}

pf_status pf_syn_write_report(const char *dir, const pf_syn_problem *prob, const pf_params *p0,
                        const pf_syn_result *res, const char *title, const char *finger_label,
                        const char *const files[2], pf_error *err) {
  if (!dir || !prob || !p0) return pf_seterr(err, PF_ERR_INVALID, "report: NULL argument");
  pf_syn_sample *s = malloc(sizeof *s * NS);
  if (!s) return pf_seterr(err, PF_ERR_NOMEM, "report: out of memory");
  pf_params p = *p0;
  pf_syn_map_object(&prob->base, &p);
  pf_syn_eval ev;
  int st = pf_syn_evaluate(prob, &p, NS, s, &ev, err);
  if (st) { free(s); return st; }
  pf_report *r = pf_report_create(dir, title ? title : "Linkage synthesis", err);
  if (!r) { free(s); return err ? err->status : PF_ERR_IO; }
  const pf_finger *f = &prob->finger;
  pf_report_para(r, "Finger %s: phalanges %.2f / %.2f / %.2f mm, MCP [%.0f, %.0f] deg, PIP "
                    "[%.0f, %.0f] deg, DIP = %.3g PIP; reach %.2f mm. Placement: **%s**. "
                    "Objective: %s. Muscle, spring, valve and controller from the base "
                    "parameters.",
                 finger_label ? finger_label : "", f->L_p * 1e3, f->L_m * 1e3, f->L_d * 1e3,
                 f->qm_min / PF_RAD_PER_DEG, f->qm_max / PF_RAD_PER_DEG, f->qp_min / PF_RAD_PER_DEG, f->qp_max / PF_RAD_PER_DEG,
                 f->dip_ratio, ev.reach_m * 1e3, pf_syn_placement_name(prob->placement),
                 prob->objective == PF_SYN_OBJ_PATH ? "path (ordered match to the natural flexion path)"
                                                    : "range (angle P sweeps about O)");
  /* the verdict at the top quotes the verifying simulation (run again for its section) */
  double rmse = NAN;
  {
    pf_error e2;
    if (pf_syn_simulate_mapped(&prob->base, &p, NULL, &rmse, &e2) != PF_OK) rmse = NAN;
  }
  add_verdict(r, prob, &ev, res, rmse);
  add_assembly_note(r, &p, &ev);
  add_dimensions(r, &p, res);
  add_performance(r, &ev, rmse);
  add_margins(r, prob, &ev);
  add_drawing(r, prob, &p, s);
  add_curves(r, s);
  add_simulation(r, prob, &p, files);
  if (res) {
    pf_report_heading(r, 2, "How it was found");
    pf_report_bullet(r, "algorithm: %s", res->algorithm);
    pf_report_bullet(r, "evaluations: %ld, CPU time %.2f s, wall time %.2f s", res->evaluations,
                     res->cpu_s, res->wall_s);
  }
  free(s);
  return pf_report_close(r, err);
}
