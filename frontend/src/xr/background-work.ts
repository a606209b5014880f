/**
 * The page's background work that what it shows waits for: nearby queries and model loads in flight.
 * `window.campataAr.backgroundWork` reads how many there are. The replay harness holds the session
 * clock while any is in flight, so a replay shows the models at the same session time on any machine
 * (in the field they take a fraction of a second).
 */

let inFlight = 0;

/** `work`, counted while it runs. */
export async function backgroundWork<T>(work: Promise<T>): Promise<T> {
  inFlight++;
  try {
    return await work;
  } finally {
    inFlight--;
  }
}

export function backgroundWorkInFlight(): number {
  return inFlight;
}
