/*
 * scr: an SCR (Simulated Car Racing) protocol server as a TORCS 1.3.7 robot
 * module, written for this project from the protocol description (see
 * shared/DESIGN.md, "SCR protocol facts") and TORCS's robot interface.
 *
 * Copyright (C) 2026 the opgd-torcs authors.
 *
 * This program is free software; you can redistribute it and/or modify it
 * under the terms of the GNU General Public License as published by the Free
 * Software Foundation; either version 2 of the License, or (at your option)
 * any later version.
 *
 * One module, up to 10 cars: car i (robot index i) serves UDP port
 * SCR_BASE_PORT + i (3001 + i by default). Per control tick (0.02 s of race
 * time) it sends every SCR sensor, waits for the client's action up to
 * SCR_TIMEOUT_US (10000 us by default), reuses the last action on timeout,
 * and applies it; answers still queued from earlier ticks are discarded
 * before each new message goes out (see discard_queued). `(meta 1)` answers
 * `***restart***` and ends the race cleanly; the end of the race sends
 * `***shutdown***`.
 *
 * Environment: SCR_BASE_PORT, SCR_TIMEOUT_US, SCR_NOISY=1 (the `-noisy`
 * sensor noise), SCR_SEED (its generator's seed), SCR_IDENTIFY_TIMEOUT_S
 * (give up waiting for a client; 0, the default, waits for ever).
 */

#include <arpa/inet.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <netinet/in.h>
#include <random>
#include <string>
#include <sys/select.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <car.h>
#include <raceman.h>
#include <robot.h>
#include <robottools.h>
#include <tgf.h>
#include <track.h>

namespace {

const int MAX_CARS = 10;
const int BEAMS = 19;
const int FOCUS_BEAMS = 5;
const int SECTORS = 36;
const double RANGE = 200.0;
/* Race time between two focus readings: the captures read focus every 50
 * ticks of 0.02 s, or every 46 when TORCS's ticks run 11 physics steps. */
const double FOCUS_COOLDOWN = 1.0;

struct Action {
    double accel = 0, brake = 0, steer = 0, clutch = 0;
    int gear = 1, focus = 0, meta = 0;
};

struct Client {
    int sock = -1;
    sockaddr_in peer{};
    bool identified = false;
    bool restarting = false; /* (meta 1) seen: silent until the race ends */
    float angles[BEAMS];
    Action last;
    int focus_request = 360; /* none yet */
    /* The first reading comes at the green light (race time 0). */
    double last_focus = -FOCUS_COOLDOWN;
    /* distRaced as the SCR server reports it: the distance driven along
     * the track since the first message (0 on the grid), not TORCS's. */
    double dist_raced = 0, prev_from_start = -1;
};

Client clients[MAX_CARS];
tTrack *current_track = nullptr;
std::mt19937_64 noise_rng;

long env_long(const char *name, long fallback) {
    const char *v = getenv(name);
    return v && *v ? strtol(v, nullptr, 10) : fallback;
}

/* The environment's settings, read once when TORCS loads the module. */
struct Settings {
    long base_port = 3001, timeout_us = 10000, identify_timeout_s = 0;
    bool noisy = false;
    unsigned long seed = 0;
    /* SCR_TELEMETRY=FILE: one line per tick of what the simulation keeps
     * from the client (wheel loads, slips), to compare against the
     * project's simulator; nothing an SCR client can see. */
    FILE *telemetry = nullptr;
    /* SCR_TELEMETRY_CARS=FILE: every car of the race (the robots too), one
     * line each per tick: where it is, how fast and what it commands, to
     * see where a robot's lap gains on a policy's. */
    FILE *cars = nullptr;
};
Settings settings;

void load_settings() {
    settings.base_port = env_long("SCR_BASE_PORT", 3001);
    settings.timeout_us = env_long("SCR_TIMEOUT_US", 10000);
    settings.identify_timeout_s = env_long("SCR_IDENTIFY_TIMEOUT_S", 0);
    settings.noisy = env_long("SCR_NOISY", 0) != 0;
    settings.seed = (unsigned long)env_long("SCR_SEED", 0);
    noise_rng.seed(settings.seed);
    const char *telemetry = getenv("SCR_TELEMETRY");
    if (telemetry && *telemetry && !settings.telemetry) {
        settings.telemetry = fopen(telemetry, "w");
        if (!settings.telemetry) perror(telemetry);
    }
    const char *cars = getenv("SCR_TELEMETRY_CARS");
    if (cars && *cars && !settings.cars) {
        settings.cars = fopen(cars, "w");
        if (!settings.cars) perror(cars);
    }
}

/* Another car's centre in this car's frame: ahead (x), to the left (y) and
 * how far, m. */
struct Offset {
    double ahead, left, dist;
};

Offset offset_of(const tCarElt *car, const tCarElt *o) {
    double dx = o->_pos_X - car->_pos_X, dy = o->_pos_Y - car->_pos_Y;
    double cy = cos(car->_yaw), sy = sin(car->_yaw);
    return {dx * cy + dy * sy, -dx * sy + dy * cy, hypot(dx, dy)};
}

/* A car in the race other than `car` (one out of the simulation is gone). */
bool is_other(const tCarElt *car, const tCarElt *o) { return o != car && !(o->_state & RM_CAR_STATE_NO_SIMU); }

/* Time, distance from the start, speed and acceleration in the car's frame,
 * yaw rate, then per wheel (front right, front left, rear right, rear left):
 * load (N), side and longitudinal slip speeds (m/s), spin (rad/s); then the
 * car's damage and laps, and the nearest other car ahead and to the left in
 * this car's frame (m; 0 0 with none): when, where and how a contact
 * happened. */
void log_telemetry(tCarElt *car, tSituation *s) {
    FILE *f = settings.telemetry;
    fprintf(f, "%.3f %.3f %.4f %.4f %.4f %.4f %.5f", s->currentTime, car->_distFromStartLine, car->_speed_x,
            car->_speed_y, car->_accel_x, car->_accel_y, car->_yaw_rate);
    for (int i = 0; i < 4; i++)
        fprintf(f, " %.1f %.4f %.4f %.3f", car->_reaction[i], car->_wheelSlipSide(i), car->_wheelSlipAccel(i),
                car->_wheelSpinVel(i));
    Offset nearest{0, 0, 1e9};
    for (int j = 0; j < s->_ncars; j++) {
        if (!is_other(car, s->cars[j])) continue;
        Offset o = offset_of(car, s->cars[j]);
        if (o.dist < nearest.dist) nearest = o;
    }
    fprintf(f, " %d %d %.2f %.2f\n", car->_dammage, car->_laps, nearest.ahead, nearest.left);
}

/* Per car: time, its index in the race (s->cars is in race order, which
 * changes: the index does not), laps, distance from the start (m),
 * speed (m/s), trackPos (-1 right edge, +1 left), throttle, brake, gear,
 * engine rpm as SCR reports it; a header names each index's driver first. */
void log_cars(tSituation *s) {
    FILE *f = settings.cars;
    static bool named = false;
    if (!named) {
        for (int j = 0; j < s->_ncars; j++)
            fprintf(f, "# %d %s %s\n", s->cars[j]->index, s->cars[j]->_modName, s->cars[j]->_name);
        named = true;
    }
    for (int j = 0; j < s->_ncars; j++) {
        const tCarElt *o = s->cars[j];
        if (o->_state & RM_CAR_STATE_NO_SIMU) continue;
        fprintf(f, "%.3f %d %d %.3f %.4f %.4f %.3f %.3f %d %.0f\n", s->currentTime, o->index, o->_laps, o->_distFromStartLine,
                o->_speed_x, o->_trkPos.toMiddle / (o->_trkPos.seg->width / 2), o->_accelCmd, o->_brakeCmd, o->_gear,
                o->_enginerpm * 10);
    }
}

double wrap_pi(double a) {
    while (a > M_PI) a -= 2 * M_PI;
    while (a < -M_PI) a += 2 * M_PI;
    return a;
}

/* ---- rangefinders --------------------------------------------------------
 * A beam from the car runs until it crosses a border of the main track (the
 * sides do not count), walking TORCS's own sub-segments forwards and
 * backwards. Each segment is handled in its start frame: origin at the
 * middle of its start line, x along the start tangent, y to the left; a
 * right-hand curve is mirrored into a left-hand one.
 */

struct Ray {
    double px, py, dx, dy; /* in the segment frame */
};

enum Exit { BORDER, NEXT, PREV };

/* Smallest t > t0 of the ray on the line through c with direction u, with
 * the crossing's coordinate along u in [lo, hi]; returns false when none. */
bool cross_line(const Ray &r, double cx, double cy, double ux, double uy, double lo, double hi, double t0, double *t) {
    double den = r.dx * uy - r.dy * ux;
    if (fabs(den) < 1e-12) return false;
    double tt = ((cx - r.px) * uy - (cy - r.py) * ux) / den;
    if (tt <= t0 + 1e-7) return false;
    double s = (r.px + tt * r.dx - cx) * ux + (r.py + tt * r.dy - cy) * uy;
    if (s < lo - 1e-6 || s > hi + 1e-6) return false;
    *t = tt;
    return true;
}

/* Smallest t > t0 on the circle (c, radius) whose polar angle from the start
 * radial (0, -1) counter-clockwise lies in [0, arc]. */
bool cross_circle(const Ray &r, double cy, double radius, double arc, double t0, double *t) {
    double ox = r.px, oy = r.py - cy;
    double b = ox * r.dx + oy * r.dy;
    double c = ox * ox + oy * oy - radius * radius;
    double disc = b * b - c;
    if (disc < 0) return false;
    double root = sqrt(disc);
    double cand[2] = {-b - root, -b + root};
    for (double tt : cand) {
        if (tt <= t0 + 1e-7) continue;
        double qx = ox + tt * r.dx, qy = oy + tt * r.dy;
        /* angle from the start radial (0,-1) to q, counter-clockwise:
         * atan2(cross, dot) */
        double phi = atan2(qx, -qy);
        if (phi < 0) phi += 2 * M_PI;
        if (phi <= arc + 1e-9) {
            *t = tt;
            return true;
        }
    }
    return false;
}

/* Where the ray (global start, direction) leaves segment `seg` after t0.
 * The line it came in through (`entered`: NEXT means through the start
 * line, from the previous segment) is not an exit: float vertices would
 * otherwise bounce the beam between two segments. */
Exit leave(const tTrackSeg *seg, double gx, double gy, double gdx, double gdy, double t0, Exit entered, double *t) {
    double mx = (seg->vertex[TR_SL].x + seg->vertex[TR_SR].x) / 2;
    double my = (seg->vertex[TR_SL].y + seg->vertex[TR_SR].y) / 2;
    double h = seg->angle[TR_ZS];
    double ch = cos(h), sh = sin(h);
    Ray r;
    r.px = (gx - mx) * ch + (gy - my) * sh;
    r.py = -(gx - mx) * sh + (gy - my) * ch;
    r.dx = gdx * ch + gdy * sh;
    r.dy = -gdx * sh + gdy * ch;
    double half = seg->startWidth / 2;
    double best = 1e30, tt;
    Exit exit = BORDER;
    auto take = [&](bool hit, Exit e) {
        if (hit && tt < best) {
            best = tt;
            exit = e;
        }
    };
    if (seg->type == TR_STR) {
        double len = seg->length;
        take(cross_line(r, 0, half, 1, 0, 0, len, t0, &tt), BORDER);
        take(cross_line(r, 0, -half, 1, 0, 0, len, t0, &tt), BORDER);
        if (entered != PREV) take(cross_line(r, len, 0, 0, 1, -half, half, t0, &tt), NEXT);
        if (entered != NEXT) take(cross_line(r, 0, 0, 0, 1, -half, half, t0, &tt), PREV);
    } else {
        if (seg->type == TR_RGT) { /* mirror into a left-hand curve */
            r.py = -r.py;
            r.dy = -r.dy;
        }
        double radius = seg->radius, arc = seg->arc;
        take(cross_circle(r, radius, radius - half, arc, t0, &tt), BORDER);
        take(cross_circle(r, radius, radius + half, arc, t0, &tt), BORDER);
        /* end radial: from the centre (0, radius) at angle -pi/2 + arc */
        double ux = sin(arc), uy = -cos(arc);
        if (entered != PREV) take(cross_line(r, 0, radius, ux, uy, radius - half, radius + half, t0, &tt), NEXT);
        if (entered != NEXT) take(cross_line(r, 0, radius, 0, -1, radius - half, radius + half, t0, &tt), PREV);
    }
    *t = best;
    return exit;
}

/* Distance along the beam at global heading `heading` to the first border. */
double beam(const tTrackSeg *seg, double x, double y, double heading) {
    double dx = cos(heading), dy = sin(heading);
    double t = 0;
    Exit entered = BORDER; /* the beam starts inside */
    for (int steps = 0; steps < 4000 && seg; steps++) {
        double tt;
        Exit e = leave(seg, x, y, dx, dy, t, entered, &tt);
        if (tt > RANGE) return RANGE;
        t = tt;
        if (e == BORDER) return t;
        seg = e == NEXT ? seg->next : seg->prev;
        entered = e;
    }
    return RANGE;
}

/* ---- messages ------------------------------------------------------------ */

/* Appends `(name v v ...)` with C++ stream formatting (precision 6 = %g). */
void group(std::string &out, const char *name, const double *v, int n) {
    char buf[32];
    out += '(';
    out += name;
    for (int i = 0; i < n; i++) {
        snprintf(buf, sizeof buf, " %g", (double)(float)v[i]);
        out += buf;
    }
    out += ')';
}

void group1(std::string &out, const char *name, double v) { group(out, name, &v, 1); }

std::string sensors(int index, tCarElt *car, tSituation *s) {
    Client &c = clients[index];
    tTrkLocPos &p = car->_trkPos;
    tTrackSeg *seg = p.seg;
    double track_pos = p.toMiddle / (seg->width / 2);
    bool on_track = fabs(track_pos) <= 1.0;
    double angle = wrap_pi(RtTrackSideTgAngleL(&p) - car->_yaw);
    bool noisy = settings.noisy;
    std::normal_distribution<double> n_track(1.0, 0.1), n_opp(1.0, 0.02), n_focus(1.0, 0.01);

    double track[BEAMS], focus[FOCUS_BEAMS], opponents[SECTORS];
    for (int i = 0; i < BEAMS; i++) {
        track[i] = on_track ? beam(seg, car->_pos_X, car->_pos_Y, car->_yaw - c.angles[i] * M_PI / 180.0) : -1.0;
        if (noisy && track[i] > 0) track[i] *= n_track(noise_rng);
    }
    /* Focus: the previous tick's request, at most once per cooldown. */
    for (int i = 0; i < FOCUS_BEAMS; i++) focus[i] = -1.0;
    if (on_track && c.focus_request >= -90 && c.focus_request <= 90 && s->currentTime - c.last_focus > FOCUS_COOLDOWN) {
        for (int i = 0; i < FOCUS_BEAMS; i++) {
            double a = (c.focus_request + i - 2) * M_PI / 180.0;
            focus[i] = beam(seg, car->_pos_X, car->_pos_Y, car->_yaw - a);
            if (noisy) focus[i] *= n_focus(noise_rng);
        }
        c.last_focus = s->currentTime;
    }
    /* Opponents: the nearest car per 10-degree sector; sector 0 starts
     * straight behind and runs clockwise seen from above. */
    for (int i = 0; i < SECTORS; i++) opponents[i] = RANGE;
    for (int j = 0; j < s->_ncars; j++) {
        if (!is_other(car, s->cars[j])) continue;
        Offset o = offset_of(car, s->cars[j]);
        if (o.dist >= RANGE) continue;
        double rel = atan2(-o.left, o.ahead) * 180.0 / M_PI;
        int sector = (int)((rel + 180.0) / 10.0);
        if (sector > SECTORS - 1) sector = SECTORS - 1;
        if (sector < 0) sector = 0;
        if (o.dist < opponents[sector]) opponents[sector] = o.dist;
    }
    if (noisy)
        for (double &o : opponents)
            if (o < RANGE) o *= n_opp(noise_rng);

    double spin[4];
    for (int i = 0; i < 4; i++) spin[i] = car->_wheelSpinVel(i); /* FR, FL, RR, RL */

    std::string m;
    m.reserve(1200);
    group1(m, "angle", angle);
    group1(m, "curLapTime", car->_curLapTime);
    group1(m, "damage", car->_dammage);
    group1(m, "distFromStart", car->_distFromStartLine);
    double from_start = car->_distFromStartLine;
    if (c.prev_from_start >= 0) {
        double d = from_start - c.prev_from_start, len = current_track->length;
        if (d < -len / 2) d += len;
        if (d > len / 2) d -= len;
        c.dist_raced += d;
    }
    c.prev_from_start = from_start;
    group1(m, "distRaced", c.dist_raced);
    group1(m, "fuel", car->_fuel);
    group1(m, "gear", car->_gear);
    group1(m, "lastLapTime", car->_lastLapTime);
    group(m, "opponents", opponents, SECTORS);
    group1(m, "racePos", car->_pos);
    group1(m, "rpm", car->_enginerpm * 10);
    group1(m, "speedX", car->_speed_x * 3.6);
    group1(m, "speedY", car->_speed_y * 3.6);
    group1(m, "speedZ", car->_speed_z * 3.6);
    group(m, "track", track, BEAMS);
    group1(m, "trackPos", track_pos);
    group(m, "wheelSpinVel", spin, 4);
    group1(m, "z", car->_pos_Z - RtTrackHeightL(&p));
    group(m, "focus", focus, FOCUS_BEAMS);
    return m;
}

/* Reads `(tag v)` groups in any order; the first occurrence wins; unknown
 * tags are ignored; NaN and infinities become 0. */
Action parse_action(const char *msg) {
    Action a;
    bool seen[7] = {false};
    const char *tags[7] = {"accel", "brake", "gear", "steer", "clutch", "focus", "meta"};
    for (const char *p = strchr(msg, '('); p; p = strchr(p + 1, '(')) {
        for (int k = 0; k < 7; k++) {
            size_t n = strlen(tags[k]);
            if (seen[k] || strncmp(p + 1, tags[k], n) != 0 || p[1 + n] != ' ') continue;
            double v = strtod(p + 1 + n, nullptr);
            if (!std::isfinite(v)) v = 0;
            seen[k] = true;
            switch (k) {
            case 0: a.accel = v; break;
            case 1: a.brake = v; break;
            case 2: a.gear = (int)v; break;
            case 3: a.steer = v; break;
            case 4: a.clutch = v; break;
            case 5: a.focus = (int)v; break;
            case 6: a.meta = (int)v; break;
            }
        }
    }
    return a;
}

void send_to(Client &c, const std::string &msg) {
    sendto(c.sock, msg.c_str(), msg.size() + 1, 0, (sockaddr *)&c.peer, sizeof c.peer);
}

/* Waits up to `us` for a datagram; returns its length, 0 on timeout. */
int receive(Client &c, char *buf, int cap, long us, sockaddr_in *from) {
    fd_set fds;
    FD_ZERO(&fds);
    FD_SET(c.sock, &fds);
    timeval tv{us / 1000000, us % 1000000};
    if (select(c.sock + 1, &fds, nullptr, nullptr, &tv) <= 0) return 0;
    socklen_t len = sizeof *from;
    int n = recvfrom(c.sock, buf, cap - 1, 0, (sockaddr *)from, &len);
    if (n < 0) return 0;
    buf[n] = 0;
    return n;
}

/* Parses `SCR(init a0 ... a18)`; fewer than 19 angles -> -90 + 10 i. */
void read_angles(Client &c, const char *msg) {
    const char *p = strstr(msg, "(init");
    int n = 0;
    if (p) {
        p += 5;
        char *end;
        for (; n < BEAMS; n++) {
            double v = strtod(p, &end);
            if (end == p) break;
            c.angles[n] = (float)v;
            p = end;
        }
    }
    if (n < BEAMS)
        for (int i = 0; i < BEAMS; i++) c.angles[i] = -90.0f + 10.0f * i;
}

/* An init (`SCR...`) from `from`: the client's address and beam angles,
 * answered `***identified***`. False for any other datagram. */
bool accept_init(Client &c, const char *msg, const sockaddr_in &from) {
    if (strncmp(msg, "SCR", 3) != 0) return false;
    c.peer = from;
    read_angles(c, msg);
    c.identified = true;
    send_to(c, "***identified***");
    return true;
}

void identify(int index) {
    Client &c = clients[index];
    int port = (int)settings.base_port + index;
    long give_up = settings.identify_timeout_s;
    c = Client();
    c.sock = socket(AF_INET, SOCK_DGRAM, 0);
    int one = 1;
    setsockopt(c.sock, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    if (bind(c.sock, (sockaddr *)&addr, sizeof addr) < 0) {
        fprintf(stderr, "scr %d: cannot bind UDP port %d: %s\n", index, port, strerror(errno));
        exit(1);
    }
    printf("scr %d: waiting for a client on port %d\n", index, port);
    fflush(stdout);
    char buf[4096];
    for (long waited = 0; give_up == 0 || waited < give_up; waited++) {
        sockaddr_in from{};
        if (receive(c, buf, sizeof buf, 1000000, &from) >= 3 && accept_init(c, buf, from)) {
            printf("scr %d: client identified on port %d\n", index, port);
            fflush(stdout);
            return;
        }
    }
    fprintf(stderr, "scr %d: no client on port %d after %ld s\n", index, port, give_up);
    exit(1);
}

/* ---- the robot interface -------------------------------------------------- */

/* Discards what the client sent before this tick's message: answers to older
 * ticks, late or duplicated (TORCS's own SCR server would take the first of
 * them as this tick's answer, steering a tick late). A re-identifying client
 * is still accepted and a restart asked among them still counts: returns
 * whether one did. */
bool discard_queued(Client &c) {
    bool restart = false;
    char buf[4096];
    for (;;) {
        sockaddr_in from{};
        socklen_t len = sizeof from;
        int n = recvfrom(c.sock, buf, sizeof buf - 1, MSG_DONTWAIT, (sockaddr *)&from, &len);
        if (n < 0) {
            if (errno == EINTR) continue;
            return restart; /* EAGAIN: nothing left */
        }
        buf[n] = 0;
        if (!accept_init(c, buf, from) && parse_action(buf).meta == 1) restart = true;
    }
}

void new_track(int, tTrack *track, void *, void **settings, tSituation *) {
    current_track = track;
    *settings = nullptr; /* the car's own setup */
}

void new_race(int index, tCarElt *, tSituation *) { identify(index); }

void drive(int index, tCarElt *car, tSituation *s) {
    Client &c = clients[index];
    if (settings.cars && index == 0) log_cars(s); /* before this car's commands are cleared */
    memset(&car->ctrl, 0, sizeof car->ctrl);
    car->_brakeCmd = 1.0f;
    if (c.restarting) return; /* the race is ending: the client waits for the next */
    if (settings.telemetry) log_telemetry(car, s);
    char buf[4096];
    sockaddr_in from{};
    Action a = c.last;
    if (discard_queued(c)) {
        a.meta = 1;
    } else {
        send_to(c, sensors(index, car, s));
        if (receive(c, buf, sizeof buf, settings.timeout_us, &from) > 0) {
            if (!accept_init(c, buf, from)) a = parse_action(buf); /* else a client re-identifying */
        } else {
            printf("Timeout for client answer\n");
        }
    }
    if (a.meta == 1) {
        send_to(c, "***restart***");
        printf("scr %d: restart asked at %.2f s: the race ends\n", index, s->currentTime);
        fflush(stdout);
        c.identified = false; /* the client re-identifies: no ***shutdown*** */
        c.restarting = true;
        s->_raceState = RM_RACE_ENDED; /* the race ends cleanly, results written */
        a = Action();
    }
    c.last = a;
    c.focus_request = a.focus;
    car->_accelCmd = (tdble)a.accel;
    car->_brakeCmd = (tdble)a.brake;
    car->_clutchCmd = (tdble)a.clutch;
    car->_steerCmd = (tdble)a.steer;
    car->_gearCmd = a.gear;
}

int pit_cmd(int, tCarElt *, tSituation *) { return ROB_PIT_IM; }

void end_race(int index, tCarElt *, tSituation *) {
    Client &c = clients[index];
    if (c.identified) send_to(c, "***shutdown***");
    c.identified = false;
}

void shutdown(int index) {
    Client &c = clients[index];
    if (settings.telemetry) fflush(settings.telemetry);
    if (settings.cars) fflush(settings.cars);
    if (c.identified) send_to(c, "***shutdown***");
    if (c.sock >= 0) close(c.sock);
    c = Client();
}

int init_robot(int index, void *pt) {
    tRobotItf *itf = (tRobotItf *)pt;
    itf->rbNewTrack = new_track;
    itf->rbNewRace = new_race;
    itf->rbDrive = drive;
    itf->rbPitCmd = pit_cmd;
    itf->rbEndRace = end_race;
    itf->rbShutdown = shutdown;
    itf->index = index;
    return 0;
}

} // namespace

/* The module's entry point: TORCS looks it up by the module's name. */
extern "C" int scr(tModInfo *info) {
    load_settings();
    memset(info, 0, MAX_MOD_ITF * sizeof(tModInfo));
    for (int i = 0; i < MAX_CARS; i++) {
        char name[32], desc[64];
        snprintf(name, sizeof name, "scr %d", i);
        snprintf(desc, sizeof desc, "SCR server on port %ld", settings.base_port + i);
        /* TORCS frees both when it unloads the module */
        info[i].name = strdup(name);
        info[i].desc = strdup(desc);
        info[i].fctInit = init_robot;
        info[i].gfId = ROB_IDENT;
        info[i].index = i;
    }
    return 0;
}
