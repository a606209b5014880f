/**
 * The AR page's main-thread tasks from a Chrome trace (devtools.timeline), grouped by the user-timing
 * marks the page set (`<prefix>0`, `<prefix>1`, ...): for each mark, the tasks until the next one,
 * the longest (wall time) and the one with the most CPU time (thread time: on a loaded machine a
 * task can be long while its thread waits, descheduled or blocked on another process), and where
 * they were posted from. Used by the capture benchmark and profile.
 */

export const TRACE_CATEGORIES = ['devtools.timeline', 'disabled-by-default-devtools.timeline', 'v8.execute', 'blink.user_timing', 'toplevel', 'v8'];

export interface TraceEvent {
  name: string; cat: string; ph: string; ts: number; dur?: number; tdur?: number; pid: number; tid: number;
  args?: { data?: { url?: string; functionName?: string }; name?: string; src_file?: string; src_func?: string };
}

export interface MarkedTasks {
  tasks: TraceEvent[];
  longest: TraceEvent;
  busiest: TraceEvent;
  /** Tasks over 50 ms of wall time. */
  over50: number;
}

export const wall_ms = (e: TraceEvent): number => (e.dur ?? 0) / 1000;
export const cpu_ms = (e: TraceEvent): number => (e.tdur ?? 0) / 1000;
export const postedBy = (e: TraceEvent): string => `${e.args?.src_func ?? '?'} (${e.args?.src_file?.split('/').pop() ?? '?'})`;

export function tasksAfterMarks(trace: Buffer, prefix: string): { thread: string; events: TraceEvent[]; marks: MarkedTasks[] } {
  const events = (JSON.parse(trace.toString('utf8')) as { traceEvents: TraceEvent[] }).traceEvents;
  const names = new Map<string, string>();
  for (const e of events) if (e.ph === 'M' && e.name === 'thread_name') names.set(`${e.pid}:${e.tid}`, e.args?.name ?? '');
  // The page's main thread: the one that set the marks.
  const first = events.find((e) => e.name === `${prefix}0`);
  if (!first) throw new Error(`no user-timing mark ${prefix}0 in the trace`);
  const main = `${first.pid}:${first.tid}`;
  const onMain = events.filter((e) => `${e.pid}:${e.tid}` === main && e.ph === 'X' && e.dur !== undefined);
  const marks = events.filter((e) => e.name.startsWith(prefix) && `${e.pid}:${e.tid}` === main).sort((a, b) => a.ts - b.ts);
  const out: MarkedTasks[] = [];
  for (let k = 0; k < marks.length; k++) {
    const from = marks[k]!.ts, to = k + 1 < marks.length ? marks[k + 1]!.ts : Infinity;
    const tasks = onMain.filter((e) => e.name === 'ThreadControllerImpl::RunTask' && e.ts >= from && e.ts < to);
    if (tasks.length === 0) continue;
    const longest = tasks.reduce((a, b) => (wall_ms(b) > wall_ms(a) ? b : a));
    const busiest = tasks.reduce((a, b) => (cpu_ms(b) > cpu_ms(a) ? b : a));
    out.push({ tasks, longest, busiest, over50: tasks.filter((t) => wall_ms(t) > 50).length });
  }
  return { thread: `${main} (${names.get(main) ?? '?'})`, events: onMain, marks: out };
}
