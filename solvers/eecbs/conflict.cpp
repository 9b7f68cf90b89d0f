// Conflict factories and the selection order (priority, type, earliest, tie).
#include "conflict.hpp"

namespace eecbs {

namespace {

uint32_t tie_of(int a1, int a2, int cell, int t) {
  uint32_t x = static_cast<uint32_t>(a1) * 0x9E3779B1U ^ static_cast<uint32_t>(a2) * 0x85EBCA77U ^
               static_cast<uint32_t>(cell) * 0xC2B2AE3DU ^ static_cast<uint32_t>(t) * 0x27D4EB2FU;
  x ^= x >> 15;
  x *= 0x2C1B3C6DU;
  x ^= x >> 12;
  return x;
}

}  // namespace

ConflictPtr vertex_conflict(int a1, int a2, int cell, int t) {
  auto c = std::make_shared<Conflict>();
  c->a1 = a1;
  c->a2 = a2;
  c->cell1 = cell;
  c->t = t;
  c->secondary = t;
  c->tie = tie_of(a1, a2, cell, t);
  c->constraints1 = {Constraint::vertex(a1, cell, t)};
  c->constraints2 = {Constraint::vertex(a2, cell, t)};
  return c;
}

ConflictPtr edge_conflict(int a1, int a2, int from1, int from2, int t) {
  auto c = std::make_shared<Conflict>();
  c->a1 = a1;
  c->a2 = a2;
  c->cell1 = from1;
  c->cell2 = from2;
  c->t = t;
  c->secondary = t;
  c->tie = tie_of(a1, a2, from1 * 7 + from2, t);
  c->constraints1 = {Constraint::edge(a1, from1, from2, t)};
  c->constraints2 = {Constraint::edge(a2, from2, from1, t)};
  return c;
}

ConflictPtr target_conflict(int parked, int other, int cell, int t) {
  auto c = std::make_shared<Conflict>();
  c->a1 = parked;
  c->a2 = other;
  c->type = ConflictType::Target;
  c->cell1 = cell;
  c->t = t;
  c->secondary = t;
  c->tie = tie_of(parked, other, cell, t);
  c->constraints1 = {Constraint::leq_length(parked, cell, t)};
  c->constraints2 = {Constraint::g_length(parked, cell, t)};
  return c;
}

bool prefer(const Conflict& a, const Conflict& b) {
  if (a.priority != b.priority) return a.priority < b.priority;
  if (a.type != b.type) return a.type < b.type;
  if (a.secondary != b.secondary) return a.secondary < b.secondary;
  return a.tie < b.tie;
}

}  // namespace eecbs
