// A C interface to Box2D 2.3.1 for the fidelity peer (peers/src/box2d231.rs): one world with a
// kinematic box (floor and two walls) and dynamic particles, stepped with Box2D's own
// b2World::Step. Written for polytap; Box2D itself is compiled from the sources bundled in the
// wrapped2d crate (peers/build.rs) with b2_maxPolygonVertices raised to 20, as the paper's
// icosagons require. Nothing here changes how Box2D simulates.
//
// The interface is one table of function pointers, returned by B2S_TABLE (b2s_table for the
// stock float32 build). build.rs compiles this file a second time inside a namespace, against
// a copy of Box2D whose float32 is double, with B2S_TABLE = b2d_table: the same engine in
// double precision, in the same binary.
#include <Box2D/Box2D.h>
#include <stdint.h>

#ifndef B2S_TABLE
#define B2S_TABLE b2s_table
#endif

namespace {
struct Sim {
    b2World world;
    b2Body* box;
    b2Body** bodies;
    int32_t count;
    int32_t capacity;
    explicit Sim(float32 gy) : world(b2Vec2(0.0f, gy)), box(nullptr), bodies(nullptr), count(0), capacity(0) {}
    ~Sim() { delete[] bodies; }
};

void push(Sim* s, b2Body* b) {
    if (s->count == s->capacity) {
        int32_t cap = s->capacity == 0 ? 64 : 2 * s->capacity;
        b2Body** next = new b2Body*[cap];
        for (int32_t i = 0; i < s->count; ++i) next[i] = s->bodies[i];
        delete[] s->bodies;
        s->bodies = next;
        s->capacity = cap;
    }
    s->bodies[s->count++] = b;
}

b2Body* particle(Sim* s, double x, double y, double angle, int allow_sleep) {
    b2BodyDef bd;
    bd.type = b2_dynamicBody;
    bd.position.Set((float32)x, (float32)y);
    bd.angle = (float32)angle;
    bd.allowSleep = allow_sleep != 0;
    return s->world.CreateBody(&bd);
}

void fixture(b2Body* b, const b2Shape* shape, double density, double friction, double restitution) {
    b2FixtureDef fd;
    fd.shape = shape;
    fd.density = (float32)density;
    fd.friction = (float32)friction;
    fd.restitution = (float32)restitution;
    b->CreateFixture(&fd);
}

int32_t max_polygon_vertices() { return b2_maxPolygonVertices; }
int32_t float_bytes() { return (int32_t)sizeof(float32); }

// World defaults are Box2D's: sleeping, warm starting and continuous collision on.
void* create(double gy, int allow_sleep, int continuous, int warm_starting) {
    Sim* s = new Sim((float32)gy);
    s->world.SetAllowSleeping(allow_sleep != 0);
    s->world.SetContinuousPhysics(continuous != 0);
    s->world.SetWarmStarting(warm_starting != 0);
    return s;
}

void destroy(void* p) { delete static_cast<Sim*>(p); }

// The box: a kinematic body with the floor's top at y = 0 and the walls' inner faces at x = 0
// and x = width, each a b2PolygonShape (so each has Box2D's polygon skin b2_polygonRadius).
void add_box(void* p, double width, double height, double friction, double restitution) {
    Sim* s = static_cast<Sim*>(p);
    b2BodyDef bd;
    bd.type = b2_kinematicBody;
    s->box = s->world.CreateBody(&bd);
    const double t = 0.5;  // half thickness
    b2PolygonShape floor, left, right;
    floor.SetAsBox((float32)(width / 2 + 2 * t), (float32)t, b2Vec2((float32)(width / 2), (float32)-t), 0.0f);
    left.SetAsBox((float32)t, (float32)(height / 2), b2Vec2((float32)-t, (float32)(height / 2)), 0.0f);
    right.SetAsBox((float32)t, (float32)(height / 2), b2Vec2((float32)(width + t), (float32)(height / 2)), 0.0f);
    fixture(s->box, &floor, 0.0, friction, restitution);
    fixture(s->box, &left, 0.0, friction, restitution);
    fixture(s->box, &right, 0.0, friction, restitution);
}

// A polygon from its local vertices (xy pairs). Returns 0, or -1 if Box2D would not keep every
// vertex (too many, or welded).
int32_t add_polygon(void* p, const double* xy, int32_t n, double x, double y, double angle,
                    double density, double friction, double restitution, int allow_sleep) {
    if (n < 3 || n > b2_maxPolygonVertices) return -1;
    Sim* s = static_cast<Sim*>(p);
    b2Vec2 v[b2_maxPolygonVertices];
    for (int32_t i = 0; i < n; ++i) v[i].Set((float32)xy[2 * i], (float32)xy[2 * i + 1]);
    b2PolygonShape shape;
    shape.Set(v, n);
    if (shape.m_count != n) return -1;
    b2Body* b = particle(s, x, y, angle, allow_sleep);
    fixture(b, &shape, density, friction, restitution);
    push(s, b);
    return 0;
}

void add_circle(void* p, double radius, double x, double y, double angle, double density,
                double friction, double restitution, int allow_sleep) {
    Sim* s = static_cast<Sim*>(p);
    b2CircleShape shape;
    shape.m_radius = (float32)radius;
    b2Body* b = particle(s, x, y, angle, allow_sleep);
    fixture(b, &shape, density, friction, restitution);
    push(s, b);
}

void set_box_velocity(void* p, double vy) {
    static_cast<Sim*>(p)->box->SetLinearVelocity(b2Vec2(0.0f, (float32)vy));
}

// Put the box exactly at height y (once per landing, to undo the rounding of its flight).
void set_box_height(void* p, double y) {
    static_cast<Sim*>(p)->box->SetTransform(b2Vec2(0.0f, (float32)y), 0.0f);
}

double box_height(void* p) { return static_cast<Sim*>(p)->box->GetPosition().y; }

void step(void* p, double dt, int32_t velocity_iterations, int32_t position_iterations) {
    static_cast<Sim*>(p)->world.Step((float32)dt, velocity_iterations, position_iterations);
}

int32_t count(void* p) { return static_cast<Sim*>(p)->count; }

// Six values per particle: x, y, angle, vx, vy, angular velocity.
void bodies(void* p, double* out) {
    Sim* s = static_cast<Sim*>(p);
    for (int32_t i = 0; i < s->count; ++i) {
        const b2Body* b = s->bodies[i];
        const b2Vec2& x = b->GetPosition();
        const b2Vec2& v = b->GetLinearVelocity();
        double* o = out + 6 * i;
        o[0] = x.x;
        o[1] = x.y;
        o[2] = b->GetAngle();
        o[3] = v.x;
        o[4] = v.y;
        o[5] = b->GetAngularVelocity();
    }
}

// How many particles are awake.
int32_t awake(void* p) {
    Sim* s = static_cast<Sim*>(p);
    int32_t k = 0;
    for (int32_t i = 0; i < s->count; ++i) k += s->bodies[i]->IsAwake() ? 1 : 0;
    return k;
}

// Field order is the Rust side's `Table` (peers/src/box2d231.rs).
struct Table {
    int32_t (*max_polygon_vertices)();
    int32_t (*float_bytes)();
    void* (*create)(double, int, int, int);
    void (*destroy)(void*);
    void (*add_box)(void*, double, double, double, double);
    int32_t (*add_polygon)(void*, const double*, int32_t, double, double, double, double, double, double, int);
    void (*add_circle)(void*, double, double, double, double, double, double, double, int);
    void (*set_box_velocity)(void*, double);
    void (*set_box_height)(void*, double);
    double (*box_height)(void*);
    void (*step)(void*, double, int32_t, int32_t);
    int32_t (*count)(void*);
    void (*bodies)(void*, double*);
    int32_t (*awake)(void*);
};

const Table table = {
    max_polygon_vertices, float_bytes, create, destroy, add_box, add_polygon, add_circle,
    set_box_velocity, set_box_height, box_height, step, count, bodies, awake,
};
}  // namespace

extern "C" const void* B2S_TABLE() { return &table; }
