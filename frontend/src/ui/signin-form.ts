/**
 * A page's sign-in form (`name`, `password`): on submit, signs in with what it holds, clears it
 * and calls `signedIn`; a refusal or a network failure goes to `failed` as a message.
 */
export function onSignInForm(
  form: HTMLFormElement,
  signIn: (name: string, password: string) => Promise<unknown>,
  signedIn: () => unknown,
  failed: (message: string) => void,
): void {
  form.addEventListener('submit', (event) => {
    event.preventDefault();
    const fields = new FormData(form);
    signIn(String(fields.get('name') ?? '').trim(), String(fields.get('password') ?? ''))
      .then(() => { form.reset(); return signedIn(); })
      .catch((error: unknown) => failed(error instanceof Error ? error.message : String(error)));
  });
}
