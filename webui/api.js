// Talking to the server: JSON requests with clear errors, and the message banner of the page.

export class ApiError extends Error {}

// () => Promise<token> of this tab's session (set by session.js); a request that names the
// session (`?session=`) carries the token in X-Walker-Session-Token
let sessionToken = null;
export function setSessionToken(get) { sessionToken = get; }

/** fetch JSON; throws ApiError with the server's `detail` (or "unreachable"), AbortError as is.
 *  onStatus(code), if given, gets the HTTP status first (200 or 202, 404, 429...). */
export async function requestJSON(path, { method = "GET", body, signal, onStatus } = {}) {
  let response;
  const headers = body === undefined ? {} : { "Content-Type": "application/json" };
  if (sessionToken && /[?&]session=/.test(path)) headers["X-Walker-Session-Token"] = await sessionToken();
  try {
    response = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
      signal,
    });
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(`The server is unreachable (${method} ${path}): ${err.message}. Is "walker serve" running?`);
  }
  if (onStatus) onStatus(response.status);
  const text = await response.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = null; }
  if (!response.ok) {
    const detail = data && data.detail ? data.detail : `HTTP ${response.status}`;
    throw new ApiError(`${method} ${path} failed: ${detail}`);
  }
  return data;
}

const banner = () => document.getElementById("message");

/** Show a message in the page's banner (kind "error" for now). */
export function showMessage(text) {
  const el = banner();
  el.textContent = text;
  el.hidden = false;
}

export function clearMessage() {
  const el = banner();
  el.textContent = "";
  el.hidden = true;
}
