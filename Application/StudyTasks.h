#pragma once
// A study's work as tasks (`lenssim sweep`, Documentation/Studies.md): one
// per lens (generated once, with its figures), one per reference view (the
// scene through builtin:eye, no distortion: what the similarity index
// compares against), one per job. A job waits for its lens and reference.
// Each task runs in its own process (`lenssim sweep-task`) and leaves one
// folder, staged and renamed whole, so a folder that exists is finished.
#include "LensGenerator.h"
#include "StudyFile.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace lenssim
{
enum class StudyTaskKind
{
  Lens,
  Reference,
  Job
};

struct StudyTask
{
  StudyTaskKind kind = StudyTaskKind::Job;
  size_t index = 0;          // into study.lenses, the references, or study.jobs
  std::string folder;        // relative to the sweep's output: lenses/..., references/..., jobs/...
  std::vector<size_t> needs; // tasks that must be finished first
  std::string hash;          // of the task's full parameters (a job's: its hash)
};

// A reference view: one scene, view and size.
struct StudyReference
{
  size_t scene = 0, view = 0;
  int width = 0, height = 0;
};

struct StudyPlan
{
  Study study;
  std::vector<StudyReference> references;
  std::vector<StudyTask> tasks;       // lenses, then references, then jobs
  std::vector<size_t> jobTask;        // task of each job
  std::vector<size_t> lensTask;       // task of each lens
  std::vector<LensGeneratorOptions> lensOptions; // of each generated lens (unused for lens files)
};

// Reads the study and lays out its tasks; every lens parameter is checked
// here (messages name the file and field), before anything is written.
StudyPlan planStudy(const std::string& studyPath);

// Whether a task's folder is there, whole, for these parameters.
bool taskFinished(const StudyPlan& plan, size_t task, const std::string& outDir);

// The figures' columns of results.csv (units in the names), in order: the
// lens's own first (lensFigureColumns), then the image's.
std::vector<std::string> figureColumns(const Study& study);
std::vector<std::string> lensFigureColumns();

// Runs one task in this process: its folder is staged and renamed, its
// times go to outDir/.sweep/timings/. Throws LensError for a job that
// cannot be done (its message goes to results.csv and failures.json).
void runStudyTask(const StudyPlan& plan, size_t task, const std::string& outDir);

// The lens options of a generated study lens; LensError names the field.
LensGeneratorOptions studyLensOptions(const StudyLens& lens, const std::string& source);
} // namespace lenssim
