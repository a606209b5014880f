/**
 * Sign-in with a user name and password, as on the AR page: the platform answers with a session
 * cookie shared by every page of the origin (an API token kept in localStorage, `campata.token`,
 * is honoured too, for programs and test harnesses), checked with `GET /api/users/me`.
 * Owns the small form in the page header; tells the page who is signed in (or null).
 */

import { PlatformError, type PlatformClient } from '../api/platform.ts';
import type { UserPublic } from '../api/platform.ts';
import { say } from './text.ts';

export class SignIn {
  private readonly abort = new AbortController();
  private user: UserPublic | null = null;

  constructor(
    private readonly root: HTMLElement,
    private readonly client: PlatformClient,
    private readonly onChange: (user: UserPublic | null, problem: string | null) => void,
  ) {
    const form = root.querySelector<HTMLFormElement>('form')!;
    form.addEventListener('submit', (event) => {
      event.preventDefault();
      const fields = new FormData(form);
      void this.signIn(String(fields.get('name') ?? '').trim(), String(fields.get('password') ?? ''), form);
    }, { signal: this.abort.signal });
    root.querySelector('[data-action=signout]')!.addEventListener('click', () => {
      void this.client.signOut().catch(() => undefined).finally(() => void this.check());
    }, { signal: this.abort.signal });
  }

  private async signIn(name: string, password: string, form: HTMLFormElement): Promise<void> {
    try {
      await this.client.signIn(name, password);
      form.reset();
    } catch (error) {
      this.report(error instanceof Error ? error.message : String(error));
      return;
    }
    await this.check();
  }

  private report(problem: string): void {
    this.root.dataset.signedIn = 'false';
    this.onChange(null, problem);
  }

  get current(): UserPublic | null {
    return this.user;
  }

  /** Checks the kept token; resolves with the user, or null (and the reason shown). */
  async check(): Promise<UserPublic | null> {
    const label = this.root.querySelector<HTMLElement>('[data-role=user]')!;
    let problem: string | null = null;
    this.user = null;
    if (this.client.signedIn) {
      try {
        this.user = await this.client.me();
      } catch (error) {
        if (error instanceof PlatformError && error.status === 401) {
          problem = this.client.hasToken ? say.tokenRejected : say.sessionEnded;
          this.client.setToken(null);
        } else {
          problem = error instanceof Error ? error.message : String(error);
        }
      }
    } else {
      problem = say.notSignedIn;
    }
    this.root.dataset.signedIn = String(this.user !== null);
    label.textContent = this.user ? say.signedInAs(this.user.name, this.user.role) : '';
    this.onChange(this.user, problem);
    return this.user;
  }

  dispose(): void {
    this.abort.abort();
  }
}
