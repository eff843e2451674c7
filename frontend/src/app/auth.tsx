/**
 * Who is signed in: `GET /auth/me` with the session cookie. Its answer carries the session's CSRF token, kept
 * for this tab, so that a tab opened after sign-in (same cookie, no login answer) can write as well.
 */
import { partialMatchKey, useQuery, useQueryClient } from "@tanstack/react-query";
import { createContext, useContext, type ReactNode } from "react";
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

export function AuthProvider({ children }: { children: ReactNode }) {
  const queryClient = useQueryClient();
  const me = useQuery({
    queryKey: queryKeys.me(),
    queryFn: async () => {
      try {
        const signedIn = await unwrap(await api.GET("/api/v1/auth/me"));
        if (signedIn.csrf_token) csrf.set(signedIn.csrf_token);
        return signedIn;
      } catch (error) {
        if (error instanceof ApiError && error.status === 401) return null;
        throw error;
      }
    },
    retry: false,
  });
  const signIn = async (username: string, password: string) => {
    const out = await unwrap(await api.POST("/api/v1/auth/login", { body: { username, password } }));
    csrf.set(out.csrf_token);
    const signedIn = await unwrap(await api.GET("/api/v1/auth/me"));
    queryClient.removeQueries({ predicate: (query) => !partialMatchKey(query.queryKey, queryKeys.me()) });
    queryClient.setQueryData(queryKeys.me(), signedIn);
  };
  const signOut = async () => {
    await api.POST("/api/v1/auth/logout");
    csrf.set(null);
    queryClient.removeQueries({ predicate: (query) => !partialMatchKey(query.queryKey, queryKeys.me()) });
    queryClient.setQueryData(queryKeys.me(), null);
  };
  return (
    <AuthContext.Provider value={{ me: me.data ?? null, loading: me.isPending, signIn, signOut }}>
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
