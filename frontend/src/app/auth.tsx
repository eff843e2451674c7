/**
 * Who is signed in: `GET /auth/me` with the session cookie. Its answer carries the session's CSRF token, kept
 * for this tab, so that a tab opened after sign-in (same cookie, no login answer) can write as well. A hint
 * in local storage says whether this browser signed in last; the sign-in page opened without it does not ask
 * (the answer would be a 401 in the console on every sign-in page load).
 */
import { partialMatchKey, useQuery, useQueryClient } from "@tanstack/react-query";
import { createContext, useContext, useState, type ReactNode } from "react";
import { api, csrf, unwrap } from "../api/client";
import { ApiError } from "../api/problem";
import { queryKeys } from "../api/queryKeys";
import type { Me } from "../api/types";

interface Auth {
  me: Me | null;
  loading: boolean;
  signIn: (username: string, password: string) => Promise<void>;
  signOut: () => Promise<void>;
}

const AuthContext = createContext<Auth | null>(null);

const SIGNED_IN_HINT = "anatomocap.signed-in";

function hint(signedIn: boolean) {
  try {
    if (signedIn) window.localStorage.setItem(SIGNED_IN_HINT, "1");
    else window.localStorage.removeItem(SIGNED_IN_HINT);
  } catch {
    // Storage refused (private mode): the sign-in page then asks the service, as before.
  }
}

function mayBeSignedIn(): boolean {
  try {
    return window.location.pathname !== "/sign-in" || window.localStorage.getItem(SIGNED_IN_HINT) !== null;
  } catch {
    return true;
  }
}

export function AuthProvider({ children }: { children: ReactNode }) {
  const queryClient = useQueryClient();
  const [ask] = useState(mayBeSignedIn);
  const me = useQuery({
    queryKey: queryKeys.me(),
    queryFn: async () => {
      try {
        const signedIn = await unwrap(await api.GET("/api/v1/auth/me"));
        if (signedIn.csrf_token) csrf.set(signedIn.csrf_token);
        hint(true);
        return signedIn;
      } catch (error) {
        if (error instanceof ApiError && error.status === 401) {
          hint(false);
          return null;
        }
        throw error;
      }
    },
    enabled: ask,
    retry: false,
  });
  const signIn = async (username: string, password: string) => {
    const out = await unwrap(await api.POST("/api/v1/auth/login", { body: { username, password } }));
    csrf.set(out.csrf_token);
    const signedIn = await unwrap(await api.GET("/api/v1/auth/me"));
    hint(true);
    queryClient.removeQueries({ predicate: (query) => !partialMatchKey(query.queryKey, queryKeys.me()) });
    queryClient.setQueryData(queryKeys.me(), signedIn);
  };
  const signOut = async () => {
    await api.POST("/api/v1/auth/logout");
    csrf.set(null);
    hint(false);
    queryClient.removeQueries({ predicate: (query) => !partialMatchKey(query.queryKey, queryKeys.me()) });
    queryClient.setQueryData(queryKeys.me(), null);
  };
  return (
    <AuthContext.Provider value={{ me: me.data ?? null, loading: ask && me.isPending, signIn, signOut }}>
      {children}
    </AuthContext.Provider>
  );
}

export function useAuth(): Auth {
  const auth = useContext(AuthContext);
  if (!auth) throw new Error("useAuth outside AuthProvider");
  return auth;
}

export const isManager = (me: Me | null) => me?.role === "admin" || me?.role === "lab_manager";
