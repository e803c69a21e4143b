// Where a route was taught and who drives a teach run (pure, no DOM): the teach panel's
// "who drives" label (state.teach.driver), the mark of a route taught in another scenario than
// the loaded one (route.scenario of GET /api/v1/routes; null = unknown) and the question the
// operator confirms before such a run (REST answers 409 without confirm_other_scenario).

// state.teach.driver: "pilot" (the simulated operator drives the desired path), "teleop" (the
// operator's teleop commands, which override the pilot), "none" (nobody: the robot stands).
export function teachDriverText(teach) {
  const d = teach && teach.driver;
  if (d === 'pilot') return { kind: 'pilot', text: 'Driving: simulated pilot (teleop takes over while you hold a key)' };
  if (d === 'teleop') return { kind: 'teleop', text: 'Driving: you, by teleop' };
  if (d === 'none') return { kind: 'none', text: 'Nobody drives: hold a teleop button or key' };
  return { kind: 'unknown', text: 'Driver: not reported' };
}

// null when the route was taught in the loaded scenario (or nothing is loaded); else
// { short, long } naming both.
export function scenarioMark(route, loaded) {
  if (!route || !loaded) return null;
  const taught = route.scenario;
  if (taught === loaded) return null;
  if (taught === null || taught === undefined || taught === '') {
    return { short: 'unknown scenario', long: `taught in an unknown scenario (imported without one, or stored before scenarios were recorded); loaded: ${loaded}` };
  }
  return { short: `taught in ${taught}`, long: `taught in scenario ${taught}, but ${loaded} is loaded` };
}

// The confirmation asked before starting a run on a marked route.
export function otherScenarioQuestion(route, loaded) {
  const m = scenarioMark(route, loaded);
  if (!m) return null;
  return `Route "${route.name}" was ${m.long}.\n\nIts nodes and true path belong to another world: the robot may drive through walls or the run may fail.\n\nRun it anyway?`;
}
