#pragma once
// Reading the objects of lenssim's JSON files (scene files, study files):
// every field at most once, each checked for its type and range, and the
// keys left unread reported, so a misspelt key is an error naming the file
// and the field, not a silent default.
#include "LensError.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace lenssim
{
using Json = nlohmann::ordered_json;

// A JSON file; LensError naming it if it cannot be read or parsed.
inline Json readJsonFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw LensError(path + ": cannot be opened for reading");
  try
  {
    return Json::parse(in);
  }
  catch (const std::exception& e)
  {
    throw LensError(path + ": not valid JSON (" + e.what() + ")");
  }
}

// Reads the fields of one JSON object, each at most once, and reports the
// ones left unread: a misspelt key is an error, not a silent default.
class JsonFields
{
public:
  JsonFields(const Json& j, std::string where, const std::string& source)
    : mJ(j), mWhere(std::move(where)), mSource(source)
  {
    if (!j.is_object())
      fail("", "expected a JSON object");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const
  {
    std::string at = mWhere;
    if (!key.empty())
      at += (at.empty() ? "" : ".") + key;
    throw LensError(mSource + ": " + (at.empty() ? std::string() : at + ": ") + what);
  }

  bool has(const std::string& key) const { return mJ.contains(key); }

  const Json* get(const std::string& key)
  {
    mRead.insert(key);
    auto it = mJ.find(key);
    return it == mJ.end() ? nullptr : &*it;
  }

  std::string string(const std::string& key, const std::string& fallback, bool required = false)
  {
    const Json* v = get(key);
    if (!v)
    {
      if (required)
        fail(key, "missing (expected a string)");
      return fallback;
    }
    if (!v->is_string())
      fail(key, "expected a string");
    return v->get<std::string>();
  }

  double number(const std::string& key, double fallback, double lo, double hi, const std::string& unit)
  {
    const Json* v = get(key);
    if (!v)
      return fallback;
    if (!v->is_number())
      fail(key, "expected a number (" + unit + ")");
    const double d = v->get<double>();
    if (!std::isfinite(d) || d < lo || d > hi)
    {
      std::ostringstream s;
      s << "expected " << lo << " to " << hi << " (" << unit << "), got " << d;
      fail(key, s.str());
    }
    return d;
  }

  // An array of n numbers, each within [lo, hi].
  void numbers(const std::string& key, double* out, int n, double lo, double hi, const std::string& what)
  {
    const Json* v = get(key);
    if (!v)
      return;
    if (!v->is_array() || static_cast<int>(v->size()) != n)
      fail(key, "expected " + std::to_string(n) + " numbers (" + what + ")");
    for (int i = 0; i < n; ++i)
    {
      const Json& e = (*v)[i];
      const double d = e.is_number() ? e.get<double>() : NAN;
      if (!std::isfinite(d) || d < lo || d > hi)
      {
        std::ostringstream s;
        s << "expected " << n << " numbers (" << what << "), each " << lo << " to " << hi;
        fail(key, s.str());
      }
      out[i] = d;
    }
  }

  void color(const std::string& key, double* out) { numbers(key, out, 3, 0, 1, "sRGB red, green, blue from 0 to 1"); }

  // Two colours, [[r, g, b], [r, g, b]] (a checker's).
  void colorPair(const std::string& key, double out[2][3])
  {
    const Json* v = get(key);
    if (!v)
      return;
    bool ok = v->is_array() && v->size() == 2;
    for (size_t k = 0; ok && k < 2; ++k)
    {
      const Json& c = (*v)[k];
      ok = c.is_array() && c.size() == 3;
      for (size_t i = 0; ok && i < 3; ++i)
      {
        ok = c[i].is_number() && c[i].get<double>() >= 0 && c[i].get<double>() <= 1;
        if (ok)
          out[k][i] = c[i].get<double>();
      }
    }
    if (!ok)
      fail(key, "expected two sRGB colours [[r, g, b], [r, g, b]], each channel 0 to 1");
  }

  bool boolean(const std::string& key, bool fallback)
  {
    const Json* v = get(key);
    if (!v)
      return fallback;
    if (!v->is_boolean())
      fail(key, "expected true or false");
    return v->get<bool>();
  }

  // Every key of the object must have been read.
  void finish(const std::string& expected) const
  {
    for (auto it = mJ.begin(); it != mJ.end(); ++it)
      if (!mRead.count(it.key()))
        fail(it.key(), "unknown field (expected " + expected + ")");
  }

private:
  const Json& mJ;
  std::string mWhere;
  const std::string& mSource;
  std::set<std::string> mRead;
};

} // namespace lenssim
