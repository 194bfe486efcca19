// ASSIGN_OR_RETURN(lhs, expr): evaluates an Expected<T>; returns its error from the enclosing
// function, or moves the value into lhs (a declaration's variable or any assignable field).
#pragma once

#define ANTHESIS_ROBOT_CONCAT_INNER_(a, b) a##b
#define ANTHESIS_ROBOT_CONCAT_(a, b) ANTHESIS_ROBOT_CONCAT_INNER_(a, b)
#define ANTHESIS_ROBOT_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                          \
  if (!tmp.ok()) return tmp.error();                          \
  lhs = std::move(tmp).value()
#define ASSIGN_OR_RETURN(lhs, expr) \
  ANTHESIS_ROBOT_ASSIGN_OR_RETURN_IMPL_(ANTHESIS_ROBOT_CONCAT_(assign_or_return_, __LINE__), lhs, expr)
